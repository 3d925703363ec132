"""Watch a trained agent fly: rl_zoo3's enjoy with our algorithms registered.

    python -m sb3_quadmarl.enjoy --algo matd3 --env QuadrotorMARL-v0 -f logs              # a window
    python -m sb3_quadmarl.enjoy --algo matd3 --env QuadrotorMARL-v0 --no-render -n 2000   # returns only
    python -m sb3_quadmarl.enjoy --algo matd3 --env QuadrotorMARL-v0 --env-kwargs physics:"'pybullet'"

Every flag of ``python -m rl_zoo3.enjoy`` works (--exp-id, --load-best, --load-checkpoint,
--env-kwargs, -n, --seed, ...). Left out: ``-f logs``, --algo and --env from each other, and
``--no-render`` where there is no display (see :mod:`sb3_quadmarl.zoo_scripts`).
"""

from sb3_quadmarl.zoo_scripts import run_zoo_script

if __name__ == "__main__":
    run_zoo_script("enjoy")
