"""Shared command-line plumbing: bad input becomes one line on stderr and exit code 2."""

from __future__ import annotations

import argparse
import functools
import os
import sys

from search.errors import InputError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130  # the shell's code for a run stopped by Ctrl-C


class _Help(argparse.ArgumentDefaultsHelpFormatter):
    """Shows an option's default where it has one (not for None, "not given", nor a plain switch)."""

    def _get_help_string(self, action):
        if action.default is None or (action.nargs == 0 and action.default is False):
            return action.help or ""
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """Every command's parser: ``--help`` shows each option's default; an error is one line."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Help)
        super().__init__(*args, **kwargs)

    def error(self, message):  # argparse already exits 2; keep the message to one line
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def main_guard(fn=None, *, resumable: bool = False):
    """Run ``fn`` and turn InputError and OSError into ``error: ...`` and exit code 2, and an
    interruption (Ctrl-C, or SIGTERM anywhere in the command) into one line and exit code 130.
    ``resumable``: the command has ``--resume``, and the line says so."""
    if fn is None:
        return functools.partial(main_guard, resumable=resumable)
    after = "what finished is kept" + ("; rerun with --resume to continue" if resumable else "")

    @functools.wraps(fn)
    def wrapper(argv=None):
        import signal
        import threading

        from experiments.runner import Interrupted

        def on_term(signum, frame):
            raise Interrupted("SIGTERM")

        main = threading.current_thread() is threading.main_thread()
        old = signal.signal(signal.SIGTERM, on_term) if main else None
        held = set(_LOCKS)
        try:
            return fn(argv)
        except InputError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as exc:
            where = f"{exc.filename}: " if exc.filename else ""  # never an empty name before the colon
            print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        except KeyboardInterrupt:
            print(f"interrupted: {after}", file=sys.stderr)
            return EXIT_INTERRUPTED
        except Interrupted as exc:
            print(f"interrupted ({exc}): {after}", file=sys.stderr)
            return EXIT_INTERRUPTED
        finally:
            for folder in set(_LOCKS) - held:  # the output locks this command took
                os.close(_LOCKS.pop(folder))
            if main:
                signal.signal(signal.SIGTERM, old)

    return wrapper


def seed_int(s: str) -> int:
    """argparse type of a seed: an integer >= 0 (NumPy's seeding rejects negative ones)."""
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {s!r}") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v}")
    return v


def count(lo: int, hi: int, what: str = "a count"):
    """argparse type of an integer in [lo, hi]: the upper end keeps a run inside what one machine
    can hold (a roadmap of 10^9 vertices fails late and badly, not at the door)."""

    def parse(s: str) -> int:
        try:
            v = int(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {s!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{what} must be in [{lo}, {hi}], got {v}")
        return v

    parse.__name__ = what  # argparse names the type in its messages
    return parse


# the ceilings of what a user types, checked before any work (a count past them would grow a
# task list or a disk for hours before failing)
MAX_INSTANCES = 100_000
AGENTS = count(1, 1000, "agents")
INSTANCES = count(1, MAX_INSTANCES, "instances")
NODE_LIMIT = count(1, 10**9, "node limit")
STEPS = count(1, 100_000, "steps")
VERTICES = count(2, 100_000, "vertices")
WORKERS = count(1, 256, "workers")


def time_limit(s: str) -> float:
    """argparse type of a time limit in seconds: a positive number (``inf``: none); not NaN."""
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {s!r}") from None
    if not v > 0:  # also rejects nan
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {s}")
    return v


def same_path(a, b) -> bool:
    """Whether two paths name the same file or folder (links and relative spellings resolved)."""
    import os

    if a is None or b is None:
        return False
    try:
        if os.path.exists(a) and os.path.exists(b):
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.realpath(a) == os.path.realpath(b)


def refuse_inputs(path, flag: str, inputs: dict | None) -> None:
    """InputError when output ``path`` is (or, for a folder, holds) one of ``inputs`` ({flag:
    path or list of paths}): an output never overwrites what the command reads."""
    import os

    for in_flag, given in (inputs or {}).items():
        for src in given if isinstance(given, (list, tuple)) else [given]:
            if src is None:
                continue
            if same_path(path, src):
                raise InputError(flag, f"{path} is also the input {in_flag}; write the output elsewhere")
            real_out, real_in = os.path.realpath(path), os.path.realpath(src)
            if os.path.isdir(path) and real_in.startswith(real_out + os.sep):
                raise InputError(flag, f"{path} holds the input {in_flag} ({src}); write the output elsewhere")


def check_output(
    path: str | None, flag: str, suffixes: tuple[str, ...] | None = None, inputs: dict | None = None
) -> None:
    """Fail before any work if ``path`` cannot be written: its folder missing or not writable, a
    folder in its place, a suffix outside ``suffixes``, or one of ``inputs`` ({flag: path}) in
    its place (``refuse_inputs``)."""
    import os

    if path is None:
        return
    refuse_inputs(path, flag, inputs)
    if os.path.isdir(path):
        raise InputError(flag, f"{path} is a folder; give a file name")
    if suffixes is not None and not path.lower().endswith(suffixes):
        raise InputError(flag, f"{path}: unsupported file type; use {', '.join(suffixes)}")
    d = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(d):
        raise InputError(flag, f"{d}: no such folder")
    if not os.access(d, os.W_OK):
        raise InputError(flag, f"{d}: not writable")


def check_output_dir(path: str, flag: str, inputs: dict | None = None) -> None:
    """Fail before any work if ``path`` is an existing file, its parent cannot be written, or it
    is (or holds) one of ``inputs`` (``refuse_inputs``)."""
    import os

    refuse_inputs(path, flag, inputs)

    if os.path.exists(path) and not os.path.isdir(path):
        raise InputError(flag, f"{path} is a file; give a folder")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(path) and not (os.path.isdir(parent) and os.access(parent, os.W_OK)):
        raise InputError(flag, f"{parent}: no such folder or not writable")


LOCK_FILE = ".writer.lock"
_LOCKS: dict[str, int] = {}  # folder -> the open lock file this process holds


def lock_output(folder: str, flag: str = "--out") -> None:
    """Make this process the one writer of ``folder`` (created if missing) until the command
    ends (``main_guard`` releases it): a POSIX lock on ``folder/.writer.lock`` holding the
    writer's process id, which the system also releases however the process ends (Ctrl-C,
    SIGTERM, a kill). A second writer gets an InputError naming the holder, before it writes."""
    import fcntl
    import os

    key = os.path.realpath(folder)
    if key in _LOCKS:
        return
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, LOCK_FILE)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
        os.close(fd)
        raise InputError(
            flag,
            f"{folder} is being written by process {holder} (lock {path}); wait for it to end or give another {flag}",
        ) from None
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
    _LOCKS[key] = fd


def settings_differ(old: dict, new: dict, same, may_add=(), may_grow=()) -> list[str]:
    """How a resumed run's settings ``new`` differ from the ``old`` it continues: each key of
    ``same`` must be equal, each list of ``may_add`` may gain members but not lose one, each
    count of ``may_grow`` may grow but not shrink. One phrase per difference."""
    out = [f"{k} {old.get(k)!r} -> {new.get(k)!r}" for k in same if old.get(k) != new.get(k)]
    lost = [f"{k} {x!r}" for k in may_add for x in old.get(k) or [] if x not in (new.get(k) or [])]
    if lost:
        out.append("missing " + ", ".join(lost) + " (a resumed run may add, not drop)")
    for k in may_grow:
        if isinstance(old.get(k), int) and isinstance(new.get(k), int) and new[k] < old[k]:
            out.append(f"{k} {old[k]} -> {new[k]} (may grow, not shrink)")
    return out


IMAGE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def add_dataclass_args(p: argparse.ArgumentParser, cls, title: str, skip: tuple[str, ...] = ()) -> None:
    """One option per field of the frozen dataclass ``cls`` (``field_name`` -> ``--field-name``;
    booleans as ``--x/--no-x``), with the dataclass's own default: defaults live in one place."""
    import dataclasses
    import typing

    hints = typing.get_type_hints(cls)
    helps = getattr(sys.modules[cls.__module__], "FIELD_HELP", {})
    g = p.add_argument_group(title)
    for f in dataclasses.fields(cls):
        if f.name in skip:
            continue
        flag = "--" + f.name.replace("_", "-")
        kind = hints[f.name]
        help_ = helps.get(f.name, "") + " (default %(default)s)"
        if kind is bool:
            g.add_argument(flag, action=argparse.BooleanOptionalAction, default=f.default, help=help_)
            continue
        if typing.get_origin(kind) is typing.Literal:  # a choice among names
            g.add_argument(flag, choices=typing.get_args(kind), default=f.default, help=help_)
            continue
        args = [a for a in typing.get_args(kind) if a is not type(None)]  # X | None -> X
        g.add_argument(flag, type=args[0] if args else kind, default=f.default, metavar=f.name.upper(), help=help_)


def dataclass_from_args(cls, a, **extra):
    """``cls`` from the options of ``add_dataclass_args``; a field out of range is an InputError
    naming its flag."""
    import dataclasses

    try:
        return cls(**{f.name: getattr(a, f.name) for f in dataclasses.fields(cls) if hasattr(a, f.name)}, **extra)
    except InputError as exc:
        raise InputError("--" + exc.field.replace("_", "-"), exc.message) from None
