"""The project's executables for the end-to-end tests (`iep`, `iep-viewer`, the `inspect`
example), from one build of the whole workspace with every target: the one `cargo test
--workspace` has just made in `scripts/test.sh`, so that no test builds the crates again for
another feature set, as a `cargo run -p` would (minutes on two cores)."""

from __future__ import annotations

import functools
import json
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@functools.cache
def _built() -> dict[str, str]:
    build = subprocess.run(
        ["cargo", "build", "-q", "--workspace", "--all-targets", "--message-format=json"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    )
    paths = {}
    for line in build.stdout.splitlines():
        message = json.loads(line)
        target = message.get("target", {})
        is_test = message.get("profile", {}).get("test", True)  # a binary's own unit tests
        if (
            message.get("executable")
            and not is_test
            and {"bin", "example"} & set(target.get("kind", []))
        ):
            paths[target["name"]] = message["executable"]
    return paths


def executable(name: str) -> str:
    """The path of the binary or example `name`, built (up to date) with the workspace."""
    paths = _built()
    if name not in paths:
        raise AssertionError(f"cargo built no executable {name!r} (it built {sorted(paths)})")
    return paths[name]
