"""The reproduction of the paper as resumable runs: plan (``zoo_configs/reproduce.yml``),
runs (train, checkpoint, resume, evaluate), report (table, figures, raw JSON) and compare
(rliable's statistics of a study's arms against its baseline)."""
