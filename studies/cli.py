"""A study's command line: its parser, its model from ``--reading`` / ``--set`` / ``--insect``,
the checks of its options, and :func:`run_main` (its exit status).

Every refusal is one line on stderr and exit status 2 (:class:`StudyParser`), before any
computing; Ctrl-C is exit status :data:`INTERRUPTED`. The output folder is checked and claimed
by ``studies.records.prepare_out``.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
from dataclasses import fields
from pathlib import Path

from dynamics import Conventions, ModelSpec, insects
from dynamics.conventions import NAME_OR_NUMBER, READINGS
from ocp.analysis import Analysis
from ocp.interrupt import reraise_interrupt
from ocp.threads import one_thread

from .records import FINGERPRINT

DEFAULT_READING = "paper-implied"
"""The reading a study runs when ``--reading`` is not given (``Conventions()``, ``Analysis()``)."""
_TRUE, _FALSE = ("true", "1"), ("false", "0")
C_IN_MAX = 1000.0
"""Largest input torque coefficient a study accepts on its command line [-]. The paper's
cases use 17 to 27; at C_in = 1e6 the stroke passes +-180 deg (the wing spins, outside the
model's range, ``ocp.simulate.shooting.MOTION_RANGE``), so a value above ~40 times the paper's is
taken for a typo rather than computed for hours."""


class StudyParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2.

    ``study`` (set by :func:`make_parser`) names the default ``--out``: ``results/<study>``,
    or ``results/<study>-quick`` with ``--quick`` (a quick run never lands on full results).
    """

    study = ""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_known_args(self, args=None, namespace=None):
        ns, rest = super().parse_known_args(args, namespace)
        if self.study and getattr(ns, "out", "") is None:
            ns.out = default_out(self.study, getattr(ns, "quick", False))
        return ns, rest


def default_out(study: str, quick: bool) -> Path:
    """``results/<study>``, or ``results/<study>-quick`` for a ``--quick`` run."""
    return Path("results") / (f"{study}-quick" if quick else study)


def make_parser(study: str, description: str, insect_help: str | None = None) -> StudyParser:
    """Parser with the options every study has.

    ``--out DIR``, ``--quick``, ``--force`` (see :func:`studies.records.prepare_out`), and the model: ``--reading
    NAME`` (a named reading of the paper, ``ocp.analysis.reading``), ``--set NAME=VALUE``
    (repeatable: any ``dynamics.Conventions`` or ``ocp.analysis.Analysis`` field, applied after
    the reading) and ``--insect NAME`` (a registered morphology, ``dynamics.insects``). A study
    turns them into its ``dynamics.ModelSpec`` with :func:`spec_from_args` and its
    ``Analysis`` with :func:`analysis_from_args` right after parsing. ``insect_help``
    replaces the help text of ``--insect`` (for a study that accepts only some insects).
    """
    parser = StudyParser(prog=f"python -m studies.{study}", description=description)
    parser.study = study
    parser.add_argument("--out", type=out_folder, default=None,
                        help=f"output folder (default results/{study}; with --quick results/{study}-quick)")
    parser.add_argument("--quick", action="store_true", help="a small, fast version of the study")
    parser.add_argument("--force", action="store_true",
                        help=f"write into --out even if its {FINGERPRINT} records other settings")
    parser.add_argument("--reading", choices=tuple(READINGS), default=DEFAULT_READING,
                        help=f"named reading of the paper the model follows (default {DEFAULT_READING}; "
                             "paper-pitch: the paper's thin-airfoil rotational coefficient instead of the "
                             "evidence-chosen 0.775; literal: that and tau_0 = C_in I_xx f^2)")
    parser.add_argument("--set", dest="set", action="append", default=[], metavar="NAME=VALUE",
                        help="change one dynamics.Conventions or ocp.analysis.Analysis field after the "
                             "reading, e.g. drive_reference=f_squared or lift_wings=1 (repeatable; the last "
                             "of a name wins)")
    parser.add_argument("--insect", choices=insects.names(), default=insects.DEFAULT,
                        help=insect_help or f"the registered morphology of the wing and body (default "
                                            f"{insects.DEFAULT}, Table I; dynamics/data/insects.csv cites each "
                                            "one's source)")
    return parser


def _field_value(name: str, text: str, kind: type):
    """``text`` as a value of the Conventions field ``name`` whose default is a ``kind``.

    A field of ``dynamics.conventions.NAME_OR_NUMBER`` takes one of its names as text and any
    other value as a number (``--set rotational_coefficient=0.775``).
    """
    if name in NAME_OR_NUMBER:
        if text.strip() in NAME_OR_NUMBER[name]:
            return text.strip()
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"{name} must be one of {NAME_OR_NUMBER[name]} or a number, got {text!r}") from None
    if kind is bool:
        low = text.strip().lower()
        if low in _TRUE + _FALSE:
            return low in _TRUE
        raise ValueError(f"{name} must be true or false (or 1 or 0), got {text!r}")
    try:
        return kind(text)
    except ValueError:
        what = {int: "an integer", float: "a number"}.get(kind, f"a {kind.__name__}")
        raise ValueError(f"{name} must be {what}, got {text!r}") from None


def _reading_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> tuple[Conventions, Analysis]:
    """``(Conventions, Analysis)`` of ``--reading`` with each ``--set`` item applied to the
    dataclass that has the field, in order (the last of a name wins).

    A malformed item, an unknown field or a value the field refuses is reported by
    ``parser.error`` (for a :class:`StudyParser`: one line and exit status 2), so a study
    stops before it computes anything; both halves are validated whichever one is asked for.
    """
    conv_kinds = {f.name: type(f.default) for f in fields(Conventions)}
    analysis_kinds = {f.name: type(f.default) for f in fields(Analysis)}
    changes = ({}, {})
    for item in args.set:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            parser.error(f"--set expects NAME=VALUE (e.g. --set drive_reference=f_squared), got {item!r}")
        side = 0 if name in conv_kinds else 1 if name in analysis_kinds else None
        if side is None:
            parser.error(f"--set {item}: unknown field {name!r}; choose a Conventions field "
                         f"({', '.join(conv_kinds)}) or an Analysis field ({', '.join(analysis_kinds)})")
        try:
            changes[side][name] = _field_value(name, text, (conv_kinds, analysis_kinds)[side][name])
        except ValueError as err:
            parser.error(f"--set {item}: {err}")
    try:
        return (Conventions.reading(args.reading).with_(**changes[0]),
                Analysis.reading(args.reading).with_(**changes[1]))
    except (TypeError, ValueError) as err:
        parser.error(f"--set: {err}")


def conventions_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Conventions:
    """The conventions of ``--reading`` with the ``--set`` changes of Conventions fields applied
    (errors as :func:`_reading_from_args`).

    Returns
    -------
    Conventions
        Validated by its constructor.
    """
    return _reading_from_args(parser, args)[0]


def analysis_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Analysis:
    """The analysis choices of ``--reading`` with the ``--set`` changes of Analysis fields applied
    (errors as :func:`_reading_from_args`)."""
    return _reading_from_args(parser, args)[1]


def spec_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> ModelSpec:
    """The model of ``--reading``, ``--set`` (:func:`conventions_from_args`) and ``--insect``.

    Errors go to ``parser.error`` (one line, exit status 2), before any computing.
    """
    conv = conventions_from_args(parser, args)
    try:
        return ModelSpec(conv, insects.get(getattr(args, "insect", insects.DEFAULT)))
    except ValueError as err:
        parser.error(f"--insect: {err}")


def check_c_in(parser: argparse.ArgumentParser, values, option: str = "--c-in") -> None:
    """Refuse input torque coefficients outside ``0 < C_in <= C_IN_MAX`` (or not finite), or repeated.

    ``values`` is one number or a sequence; a value given twice would be optimized twice and
    counted twice in a category's means, so a sequence must hold each value once.
    """
    values = [values] if isinstance(values, (int, float)) else list(values)
    for v in values:
        if not (math.isfinite(v) and 0 < v <= C_IN_MAX):
            parser.error(f"{option} must be a finite number in (0, {C_IN_MAX:g}] (the paper uses 17 to 27), "
                         f"got {v:g}")
    repeated = sorted({v for v in values if values.count(v) > 1})
    if repeated:
        parser.error(f"{option} must not repeat a value (each C_in is one case), got "
                     f"{', '.join(f'{v:g}' for v in repeated)} more than once")


def check_workers(parser: argparse.ArgumentParser, workers: int | None, force: bool, zero_means_all: bool = False,
                  option: str = "--workers") -> None:
    """Refuse a worker count below 1 (0 too when ``zero_means_all``: every core) or above the machine's cores.

    More processes than ``os.cpu_count()`` only share the cores (each one with its own
    compiled model and memory), so that many is taken for a typo unless ``force`` (the
    study's ``--force-workers``). None (the study's default) is accepted.
    """
    if workers is None:
        return
    low = 0 if zero_means_all else 1
    if workers < low:
        parser.error(f"{option} must be >= {low}{' (0: every core)' if zero_means_all else ''}, got {workers}")
    cores = os.cpu_count() or 1
    if workers > cores and not force:
        parser.error(f"{option} {workers} is more than this machine's {cores} cores; give at most {cores}, "
                     f"or add --force-workers to run that many processes anyway")


def check_positive(parser: argparse.ArgumentParser, value: float, option: str) -> None:
    """Refuse a value that is not a finite number > 0."""
    if not (math.isfinite(value) and value > 0):
        parser.error(f"{option} must be a finite number > 0, got {value:g}")


def out_folder(text: str) -> Path:
    """The ``--out`` argument as a Path; an empty (or blank) one is refused.

    ``Path("")`` is the current directory, so ``--out ""`` (an unset shell variable) would
    write results among whatever is there; the argument must name the folder. Raises
    ``argparse.ArgumentTypeError`` (the parser's one-line error, exit 2).
    """
    if not text.strip():
        raise argparse.ArgumentTypeError("must name a folder, got an empty string (for the current "
                                         "directory give --out .)")
    return Path(text)


def _prog(main) -> str:
    """The command the user typed to run ``main``'s study, as the parser's errors name it.

    ``python -m studies.sweep`` runs the module as ``__main__``; its import name is then that
    module's ``__spec__.name`` (``StudyParser`` says ``python -m studies.<study>`` too).
    """
    module = getattr(main, "__module__", None)
    if module == "__main__":
        module = getattr(getattr(sys.modules.get("__main__"), "__spec__", None), "name", None)
    if module:
        return f"python -m {module}"
    return os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else "study"


INTERRUPTED = 130
"""Exit status of a study stopped by Ctrl-C (128 + SIGINT, as a shell reports it)."""


def run_main(main, argv=None) -> int:
    """Run a study's ``main(argv)`` and return its exit status.

    A ValueError from bad input is one line on stderr and status 2. Ctrl-C (KeyboardInterrupt,
    also when CasADi turned it into an error of a solve: ``ocp.interrupt``) is one line and
    status :data:`INTERRUPTED`: outputs are written whole or not at all (:func:`studies.atomic.atomic_path`),
    so the folder keeps what was finished before and nothing half done.

    The study runs with single-threaded BLAS (``ocp.threads.one_thread``: numpy's and
    CasADi's OpenBLAS, the one Ipopt's MUMPS uses): its linear algebra is small (Fourier fits of
    1000 x 21, 6 x 6 monodromies), where a multithreaded BLAS only spins and, on a loaded
    machine, slows every fit (``docs/performance.md``); and a long Ipopt solve factorized with
    another thread count can end at another local optimum, so a study's answer would depend on
    the machine's cores. The worker processes run single-threaded too.
    """
    try:
        # an error that escapes after Ctrl-C is the interrupt's
        with reraise_interrupt(), one_thread():
            return main(argv) or 0
    except KeyboardInterrupt:
        print(f"{_prog(main)}: interrupted; the results folder keeps what was finished", file=sys.stderr)
        return INTERRUPTED
    except ValueError as err:
        print(f"{_prog(main)}: error: {err}", file=sys.stderr)
        return 2
