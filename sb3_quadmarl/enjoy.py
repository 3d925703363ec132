"""Watch a trained agent fly: rl_zoo3's enjoy with our algorithms registered.

    python -m sb3_quadmarl.enjoy --algo matd3 --env QuadrotorMARL-v0 -f logs              # a window
    python -m sb3_quadmarl.enjoy --algo matd3 --env QuadrotorMARL-v0 --no-render -n 2000   # returns only

Every flag of ``python -m rl_zoo3.enjoy`` works; see :func:`sb3_quadmarl.zoo_scripts.with_defaults`.
"""

from sb3_quadmarl.zoo_scripts import run_zoo_script

if __name__ == "__main__":
    run_zoo_script("enjoy")
