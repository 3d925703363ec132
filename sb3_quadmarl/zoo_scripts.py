"""Run one of rl_zoo3's command-line scripts with our algorithms registered (the zoo checks
``--algo`` before it imports ``--gym-packages``) and our defaults filled in."""

from __future__ import annotations

import runpy
import sys
from collections.abc import Sequence

from sb3_quadmarl import zoo
from sb3_quadmarl.envs.rendering import has_display
from sb3_quadmarl.zoo import DEFAULT_ALGO, DEFAULT_ENV


def _given(argv: Sequence[str], *flags: str) -> bool:
    return any(arg.split("=", 1)[0] in flags for arg in argv)


def _value(argv: Sequence[str], *flags: str) -> str | None:
    for i, arg in enumerate(argv):
        name, _, inline = arg.partition("=")
        if name in flags:
            return inline or (argv[i + 1] if i + 1 < len(argv) else None)
    return None


def with_defaults(argv: Sequence[str], script: str) -> list[str]:
    """``argv`` with what it leaves out filled in: ``-f logs`` (not the zoo's hub agents),
    ``--algo`` from ``--env`` and ``--env`` from ``--algo``, and for enjoy without a display ``--no-render``.

    :param argv: the command line, without the program name.
    :param script: the zoo script it is for (``"enjoy"``, ``"record_video"``).
    """
    out = list(argv)
    if _given(out, "-h", "--help"):
        return out
    if not _given(out, "-f", "--folder"):
        out += ["-f", "logs"]
    env_id, algo = _value(out, "--env"), _value(out, "--algo")
    if algo is None:
        algo = DEFAULT_ALGO.get(env_id, "matd3")
        out += ["--algo", algo]
    if env_id is None and algo in DEFAULT_ENV:
        out += ["--env", DEFAULT_ENV[algo]]
    if script == "enjoy" and not _given(out, "--no-render") and not has_display():
        print("sb3_quadmarl.enjoy: no display here, so no window: adding --no-render "
              "(python -m sb3_quadmarl.record_video writes a video instead)", file=sys.stderr)
        out.append("--no-render")
    return out


def run_zoo_script(script: str, argv: Sequence[str] | None = None) -> None:
    """Run ``rl_zoo3.<script>`` as ``python -m`` would, on ``argv`` with our defaults.

    :param script: module name inside rl_zoo3 (``"enjoy"``, ``"record_video"``).
    :param argv: the command line, without the program name (default: ``sys.argv[1:]``).
    """
    argv = with_defaults(sys.argv[1:] if argv is None else argv, script)
    zoo.register()
    module = f"rl_zoo3.{script}"
    sys.argv = [module, *argv]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
