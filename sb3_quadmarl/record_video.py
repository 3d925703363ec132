"""Record a video of a trained agent (real time, from the env's ``rgb_array`` frames): rl_zoo3's
record_video with our algorithms registered; every flag of ``python -m rl_zoo3.record_video`` works.

    python -m sb3_quadmarl.record_video --algo matd3 --env QuadrotorMARL-v0 -f logs -n 1000 -o videos
"""

from sb3_quadmarl.zoo_scripts import run_zoo_script

if __name__ == "__main__":
    run_zoo_script("record_video")
