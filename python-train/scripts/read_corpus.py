"""Reads every OBJ and PLY file of a folder with iep-geom, as a new user's files would be read,
and prints a Markdown table: a mesh (vertices, faces, what `validate` says), a point set (the
file has no faces: `load_points` reads it), or the error; a Rust panic counts as a crash.

    .venv/bin/python python-train/scripts/read_corpus.py DIR
"""

import argparse
import sys
from pathlib import Path

import iep_geom


def read(path: Path) -> tuple[str, str]:
    """The outcome of reading `path` (mesh, points, error or crash) and its detail."""
    try:
        v, f = iep_geom.load_mesh(path)
    except (OSError, ValueError) as mesh_error:
        try:
            points = iep_geom.load_points(path)
        except (OSError, ValueError):
            return "error", str(mesh_error).replace("|", "\\|")
        return "points", f"{len(points)} points ({mesh_error})"
    except BaseException as crash:  # a Rust panic surfaces as pyo3's PanicException
        if isinstance(crash, KeyboardInterrupt):
            raise
        return "crash", f"{type(crash).__name__}: {crash}"
    report = iep_geom.validate(v, f)
    notes = [
        f"{len(report[key])} {key.replace('_', ' ')}"
        for key in ("degenerate_faces", "unreferenced_vertices")
        if len(report[key])
    ]
    detail = f"{len(v)} vertices, {len(f)} faces"
    return "mesh", detail + (f" ({', '.join(notes)})" if notes else "")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    args = parser.parse_args()
    files = sorted(p for p in args.folder.iterdir() if p.suffix.lower() in {".obj", ".ply"})
    counts: dict[str, int] = {}
    print("| file | outcome | detail |\n|---|---|---|")
    for path in files:
        outcome, detail = read(path)
        counts[outcome] = counts.get(outcome, 0) + 1
        print(f"| {path.name} | {outcome} | {detail} |")
    print("\n" + ", ".join(f"{n} {outcome}" for outcome, n in sorted(counts.items())))
    return 1 if counts.get("crash") else 0


if __name__ == "__main__":
    sys.exit(main())
