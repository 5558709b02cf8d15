"""A dataset in one small file: the samples without the roadmaps, which are rebuilt from the seeds.

    python -m experiments.pack_data pack DATA_DIR OUT.npz
    python -m experiments.pack_data unpack OUT.npz DATA_DIR [--workers 2]

A shard of ``experiments.generate_data`` stores its instance's roadmap (most of its bytes on
dense roadmaps) beside the samples. Every instance is rebuilt exactly by
``search.instance.random_instance`` from what the shard's metadata and the manifest record
(environment, agent count, seed, vertex count), so ``pack`` keeps only the samples, the agents
and a SHA-256 fingerprint of each roadmap, plus the manifest and the skip markers of unsolved
instances. ``unpack`` rebuilds each instance, refuses any whose roadmap or agents differ from
the fingerprint (another NumPy, another generator: the error names the instance), and writes the
same shards, markers and manifest as the original directory; ``generate_data --resume`` and
training then work on it as on the original. Written atomically; ``unpack`` into a non-empty
directory is refused.
"""

from __future__ import annotations

import glob
import hashlib
import io
import json
import os
import sys
import zipfile

import numpy as np

from experiments.cli import Parser, check_output, main_guard
from search.errors import InputError

FORMAT = "jgt-packed-dataset/1"
FIELDS = ("node_id", "parent_id", "positive", "depth", "cost", "paths")
OPTIONAL = ("lower_bound", "agent", "group")  # in shards written since they were added


def fingerprint(positions, indptr, indices, starts, goals, radii) -> str:
    h = hashlib.sha256()
    for a, dt in ((positions, np.float64), (indptr, np.int32), (indices, np.int32)):
        h.update(np.ascontiguousarray(a, dtype=dt).tobytes())
    for a, dt in ((starts, np.int32), (goals, np.int32), (radii, np.float64)):
        h.update(np.ascontiguousarray(a, dtype=dt).tobytes())
    return h.hexdigest()


def pack(directory: str, out: str) -> dict:
    from jgt.dataset import SHARD_GLOB, SKIP_GLOB, read_manifest, read_shard
    from search.instance import write_bytes_atomic

    manifest = read_manifest(directory)
    shards = sorted(glob.glob(os.path.join(directory, SHARD_GLOB)))
    skips = sorted(glob.glob(os.path.join(directory, SKIP_GLOB)))
    index: list[dict] = []
    chunks: dict[str, list[np.ndarray]] = {f: [] for f in FIELDS + OPTIONAL}
    for path in shards:
        s = read_shard(path)
        entry = {
            "index": s.index,
            "meta": s.meta,
            "fingerprint": fingerprint(s.positions, s.indptr, s.indices, s.starts, s.goals, s.radii),
            "shapes": {},
            "dtypes": {},
        }
        for f in FIELDS + OPTIONAL:
            if getattr(s, f) is None:
                continue
            a = np.asarray(getattr(s, f))
            entry["shapes"][f] = list(a.shape)
            entry["dtypes"][f] = a.dtype.str
            chunks[f].append(a.reshape(-1))
        index.append(entry)
    markers = []
    for path in skips:
        with open(path) as fh:
            markers.append({"name": os.path.basename(path), "meta": json.load(fh)})
    header = {"format": FORMAT, "manifest": manifest, "shards": index, "skips": markers}
    arrays = {}
    for f in FIELDS + OPTIONAL:
        parts = chunks[f]
        if not parts:
            if f in FIELDS:
                arrays[f] = np.zeros(0, np.int32)
            continue
        wide = np.result_type(*[p.dtype for p in parts])
        arrays[f] = np.concatenate([p.astype(wide) for p in parts])
    buf = io.BytesIO()
    np.savez_compressed(buf, header=np.frombuffer(json.dumps(header).encode(), dtype=np.uint8), **arrays)
    write_bytes_atomic(out, buf.getvalue())
    return {"shards": len(index), "skips": len(markers), "bytes": len(buf.getvalue())}


def _read_packed(path: str) -> tuple[dict, dict]:
    try:
        with np.load(path) as z:
            d = {k: z[k] for k in z.files}
        header = json.loads(d.pop("header").tobytes().decode())
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, UnicodeDecodeError) as exc:
        raise InputError(path, f"unreadable packed dataset ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise InputError(path, f"expected format {FORMAT!r}")
    missing = [f for f in FIELDS if f not in d]
    if missing:
        raise InputError(path, f"packed dataset lacks {missing}")
    return header, d


def _rebuild(task: dict) -> int:
    """Worker: one shard rebuilt from its seed, checked and written. Module-level: it pickles."""
    from jgt.dataset import write_shard
    from search.instance import random_instance

    meta = task["meta"]
    inst = random_instance(meta["env"], int(meta["agents"]), int(meta["seed"]), int(task["vertices"]))
    rm = inst.roadmap
    got = fingerprint(rm.positions, rm.indptr, rm.indices, inst.starts, inst.goals, inst.radii)
    if got != task["fingerprint"]:
        raise InputError(
            "unpack",
            f"instance {task['index']} (seed {meta['seed']}) rebuilds to a different roadmap or agents "
            "than it was packed with (another NumPy or generator version?)",
        )
    write_shard(task["out"], task["index"], inst, task["samples"], meta)
    return task["index"]


def unpack(path: str, directory: str, workers: int = 1) -> dict:
    from experiments.runner import map_tasks
    from jgt.dataset import MANIFEST
    from search.instance import write_bytes_atomic

    header, arrays = _read_packed(path)
    if os.path.isdir(directory) and os.listdir(directory):
        raise InputError(directory, "not empty; unpack into a new directory")
    vertices = header["manifest"].get("config", {}).get("vertices")
    if not isinstance(vertices, int):
        raise InputError(path, "the manifest records no vertex count")
    os.makedirs(directory, exist_ok=True)
    offsets = dict.fromkeys(FIELDS + OPTIONAL, 0)
    tasks = []
    for entry in header["shards"]:
        samples = {}
        for f in FIELDS + tuple(f for f in OPTIONAL if f in entry["shapes"]):
            if f not in arrays:
                raise InputError(path, f"packed dataset lacks {f!r}")
            shape = entry["shapes"][f]
            n = int(np.prod(shape)) if shape else 1
            a = arrays[f][offsets[f] : offsets[f] + n]
            if len(a) != n:
                raise InputError(path, f"truncated field {f!r} at instance {entry['index']}")
            samples[f] = a.astype(np.dtype(entry["dtypes"][f])).reshape(shape)
            offsets[f] += n
        tasks.append(
            {
                "index": entry["index"],
                "meta": entry["meta"],
                "fingerprint": entry["fingerprint"],
                "samples": samples,
                "vertices": vertices,
                "out": directory,
            }
        )
    for f in FIELDS + tuple(f for f in OPTIONAL if f in arrays):
        if offsets[f] != len(arrays[f]):
            raise InputError(path, f"field {f!r} holds more values than its shards")
    for _ in map_tasks(_rebuild, tasks, workers=workers, progress=False, desc="unpack"):
        pass
    for m in header["skips"]:
        name = os.path.basename(m["name"])
        write_bytes_atomic(os.path.join(directory, name), json.dumps(m["meta"], sort_keys=True).encode())
    man = json.dumps(header["manifest"], indent=1, sort_keys=True).encode()
    write_bytes_atomic(os.path.join(directory, MANIFEST), man)  # last: the directory is complete
    return {"shards": len(tasks), "skips": len(header["skips"])}


def parse(argv):
    p = Parser(prog="python -m experiments.pack_data", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True, help="pack or unpack")
    a = sub.add_parser("pack", help="DATA_DIR -> OUT.npz")
    a.add_argument("directory", help="dataset folder")
    a.add_argument("out", help="the packed file to write (.npz)")
    b = sub.add_parser("unpack", help="PACKED.npz -> DATA_DIR")
    b.add_argument("packed", help="a packed dataset (.npz)")
    b.add_argument("directory", help="dataset folder")
    b.add_argument("--workers", type=int, default=1, help="worker processes rebuilding roadmaps")
    args = p.parse_args(argv)
    if args.command == "unpack" and args.workers < 1:
        p.error("--workers must be at least 1")
    return args


@main_guard
def main(argv=None) -> int:
    a = parse(argv)
    if a.command == "pack":
        check_output(a.out, "out", (".npz",), {"directory": a.directory})  # before any work
    if a.command == "pack":
        r = pack(a.directory, a.out)
        print(f"{r['shards']} shards and {r['skips']} skip markers in {a.out} ({r['bytes'] / 1e6:.1f} MB)")
    else:
        r = unpack(a.packed, a.directory, a.workers)
        print(f"{r['shards']} shards and {r['skips']} skip markers rebuilt in {a.directory}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
