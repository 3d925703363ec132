"""The reproduction of the paper as resumable runs: plan (``zoo_configs/reproduce.yml``),
runs (train, checkpoint, resume, evaluate) and report (table, figures, raw JSON)."""
