"""Prints the ablation table of docs/TRAINING.md from evaluation reports: for each run, the
refined model's extrinsic error (and its ratio to "shape unchanged") and intrinsic error on
every split, with the raw network's extrinsic error and the run's wall time beside it.

    python python-train/scripts/ablation_table.py runs/ablation/times.txt \
        NAME=runs/ablation/NAME.eval/report.json ...
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

SPLITS = ("unseen_subjects", "unseen_poses", "unseen_both")


def row(models: dict, name: str) -> dict:
    """A row's splits by its name (a supervised model's rows carry " (supervised)")."""
    for key in (name, f"{name} (supervised)"):
        if key in models:
            return models[key]["splits"]
    raise KeyError(f"no row {name!r} (rows: {', '.join(models)})")


def main() -> None:
    times = {}
    for line in Path(sys.argv[1]).read_text().splitlines():
        name, key, value = line.split()
        if key == "train_s":
            times[name] = int(value)
    splits = " | ".join(f"{s} refined (raw)" for s in SPLITS)
    head = f"| run | time | {splits} | edge err. (subjects / both) |"
    rows = [head, "|" + "---|" * (len(SPLITS) + 3)]
    baselines_done = False
    for arg in sys.argv[2:]:
        name, path = arg.split("=", 1)
        models = json.loads(Path(path).read_text())["models"]
        unchanged = models["shape unchanged"]["splits"]
        if not baselines_done:
            for base in ("shape unchanged", "pose source copied", "geometric"):
                splits = models[base]["splits"]
                cells = [f"{100 * splits[s]['disentanglement_error']:.1f} cm" for s in SPLITS]
                edge = " / ".join(
                    f"{100 * splits[s]['edge_length_error']:.1f}" for s in SPLITS[::2]
                )
                rows.append(f"| {base} | – | " + " | ".join(cells) + f" | {edge} % |")
            baselines_done = True
        refined, raw = row(models, f"{name}, refined"), row(models, name)
        cells = []
        for s in SPLITS:
            err = refined[s]["disentanglement_error"]
            ratio = err / unchanged[s]["disentanglement_error"]
            raw_err = raw[s]["disentanglement_error"]
            cells.append(f"{100 * err:.1f} cm ({ratio:.2f}×; raw {100 * raw_err:.1f})")
        edge = " / ".join(f"{100 * refined[s]['edge_length_error']:.1f}" for s in SPLITS[::2])
        minutes = f"{times[name] / 60:.0f} min" if name in times else "?"
        rows.append(f"| {name} | {minutes} | " + " | ".join(cells) + f" | {edge} % |")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
