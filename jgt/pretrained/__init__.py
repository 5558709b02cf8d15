"""Shipped trained models: ``resolve("maze")`` is the directory of the model trained on Maze.

Anywhere a checkpoint directory is asked for (``--checkpoint``), the name of a shipped model may
be given instead. ``README.md`` in this folder says how each was trained and how well it ranks.

A checkpoint may also be kept as one archive, ``DIR.tar.gz`` (the side studies' models under
``experiments/results`` are, and so are some shipped ones: ``NAME.tar.gz`` here): giving ``DIR``
(or the archive itself, or the shipped name) unpacks it once into ``$JGT_CACHE`` (default
``~/.cache/jgt``), keyed by the archive's content, and uses that copy. ``pack`` writes one.
"""

from __future__ import annotations

import os

HERE = os.path.dirname(os.path.abspath(__file__))


ARCHIVE = ".tar.gz"


def names() -> list[str]:
    """The shipped models' names: folders here, and archives ``NAME.tar.gz``."""
    out = set()
    for d in os.listdir(HERE):
        if d.startswith("_"):
            continue
        if os.path.isdir(os.path.join(HERE, d)):
            out.add(d)
        elif d.endswith(ARCHIVE):
            out.add(d[: -len(ARCHIVE)])
    return sorted(out)


def pack(folder: str, archive: str | None = None) -> str:
    """``folder`` as one archive (``folder.tar.gz`` unless named) holding that one folder; the
    same folder always gives the same bytes (sorted members, no times or owners), so the cache
    key of ``unpacked`` follows the content. Written atomically."""
    import gzip
    import io
    import tarfile

    from search.instance import write_bytes_atomic

    folder = folder.rstrip(os.sep)
    archive = archive or folder + ARCHIVE
    name = os.path.basename(folder)
    if os.path.basename(archive) != name + ARCHIVE:
        raise ValueError(f"{archive}: the archive of folder {name}/ must be named {name}{ARCHIVE}")
    buf = io.BytesIO()

    def clean(info: tarfile.TarInfo) -> tarfile.TarInfo:
        info.mtime, info.uid, info.gid, info.uname, info.gname = 0, 0, 0, "", ""
        return info

    with tarfile.open(fileobj=buf, mode="w") as tar:
        for root, dirs, files in os.walk(folder):
            dirs.sort()
            rel = os.path.relpath(root, os.path.dirname(folder))
            tar.add(root, arcname=rel, recursive=False, filter=clean)
            for f in sorted(files):
                tar.add(os.path.join(root, f), arcname=os.path.join(rel, f), filter=clean)
    write_bytes_atomic(archive, gzip.compress(buf.getvalue(), mtime=0))
    return archive


def unpacked(archive: str) -> str:
    """The folder a checkpoint archive (``.tar.gz`` holding one folder) unpacks to, unpacking it
    on first use (into a temporary folder, then renamed: a crash leaves no half copy)."""
    import hashlib
    import tarfile
    import tempfile

    from search.errors import InputError

    with open(archive, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()[:16]
    name = os.path.basename(archive)[: -len(ARCHIVE)]
    root = os.path.join(os.environ.get("JGT_CACHE") or os.path.expanduser("~/.cache/jgt"), "checkpoints")
    dest = os.path.join(root, f"{name}-{digest}")
    if not os.path.isdir(dest):
        os.makedirs(root, exist_ok=True)
        tmp = tempfile.mkdtemp(dir=root, prefix=".unpack-")
        import shutil

        try:
            with tarfile.open(archive) as tar:
                tar.extractall(tmp, filter="data")
        except (tarfile.TarError, OSError, EOFError) as exc:
            shutil.rmtree(tmp, ignore_errors=True)  # no half-unpacked folder left in the cache
            raise InputError("--checkpoint", f"{archive}: not a readable checkpoint archive ({exc})") from None
        inner = os.path.join(tmp, name)
        if not os.path.isdir(inner):
            shutil.rmtree(tmp, ignore_errors=True)
            raise InputError("--checkpoint", f"{archive}: holds no folder {name}/")
        try:
            os.rename(inner, dest)
        except OSError:  # another process unpacked it first
            pass
        shutil.rmtree(tmp, ignore_errors=True)
    return dest


def resolve(name_or_dir: str) -> str:
    """An existing directory as given, else its archive ``DIR.tar.gz`` unpacked (``unpacked``),
    else the shipped model of that name, else as given."""
    if name_or_dir.endswith(".tar.gz") and os.path.isfile(name_or_dir):
        return unpacked(name_or_dir)
    if not os.path.isdir(name_or_dir) and os.path.isfile(name_or_dir.rstrip(os.sep) + ".tar.gz"):
        return unpacked(name_or_dir.rstrip(os.sep) + ".tar.gz")
    if os.path.isdir(name_or_dir) or os.sep in name_or_dir:
        if os.sep not in name_or_dir and os.path.isdir(os.path.join(HERE, name_or_dir)):
            import sys

            print(
                f"warning: using the folder ./{name_or_dir}, not the shipped model {name_or_dir!r} "
                f"(give {os.path.join(HERE, name_or_dir)} for that)",
                file=sys.stderr,
            )
        return name_or_dir
    shipped = os.path.join(HERE, name_or_dir)
    if os.path.isdir(shipped):
        return shipped
    if name_or_dir and os.path.isfile(shipped + ARCHIVE):
        return unpacked(shipped + ARCHIVE)
    return name_or_dir
