"""wingbeat.studies: one runnable module per table or figure of the paper.

Only the studies (:func:`runnable`) run (``python -m studies.category_b``). The others hold what
the studies share (``studies.cli``, ``studies.records``, ``studies.paper``, ``studies.plots``...);
``python -m`` on one of them would run nothing and exit 0 whatever its arguments, so it is
refused here, before the module runs, with one line and exit status 2.
"""
import re
import sys
from pathlib import Path

_MAIN_GUARD = re.compile(r"^if __name__ == ['\"]__main__['\"]:", re.MULTILINE)


def runnable() -> tuple:
    """The studies: the package's top-level modules that run as ``python -m studies.<name>``
    (those with a ``__main__`` guard), sorted."""
    return tuple(sorted(p.stem for p in Path(__file__).parent.glob("*.py") if _MAIN_GUARD.search(p.read_text())))


def _refuse_non_study(argv) -> None:
    """Exit 2 with one line when ``argv`` (the interpreter's command line) runs ``python -m
    studies[.X]`` for a module X that is not a study."""
    argv, target, i = list(argv), None, 1
    while i < len(argv):  # the interpreter's options end at -m, -c or a script
        a = argv[i]
        if a == "-m":
            target = argv[i + 1] if i + 1 < len(argv) else ""
            break
        if a == "-c" or not a.startswith("-"):
            return
        i += 2 if a in ("-X", "-W") else 1
    if target is None or (target != "studies" and not target.startswith("studies.")):
        return
    name = target.partition(".")[2]
    studies = runnable()
    if name in studies:
        return
    what = f"python -m {target}" if name else "python -m studies"
    print(f"{what}: not a study (it holds what the studies share); run one of "
          + ", ".join(f"studies.{s}" for s in studies), file=sys.stderr)
    sys.exit(2)


_refuse_non_study(getattr(sys, "orig_argv", ()))
