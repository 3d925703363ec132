"""Record a video of a trained agent: rl_zoo3's record_video with our algorithms registered.

    python -m sb3_quadmarl.record_video --algo matd3 --env QuadrotorMARL-v0 -f logs -n 1000 -o videos

Writes ``<output folder>/<name>-step-0-to-step-<n>.mp4`` (default folder:
``<run>/videos``) from the env's ``rgb_array`` frames at 200 frames/s, i.e. in real time.
Every flag of ``python -m rl_zoo3.record_video`` works (--exp-id, --load-best,
--load-checkpoint, --env-kwargs, --seed, ...); ``-f logs`` and --algo / --env are filled in
as for :mod:`sb3_quadmarl.enjoy`.
"""

from sb3_quadmarl.zoo_scripts import run_zoo_script

if __name__ == "__main__":
    run_zoo_script("record_video")
