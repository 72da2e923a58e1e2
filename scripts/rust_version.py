#!/usr/bin/env python3
"""What scripts/test.sh verifies about the minimum Rust version (Cargo.toml's
`rust-version`), and no more:

* cargo itself refuses to build with a rustc older than `rust-version`;
* every dependency in Cargo.lock that the library, the CLI or the cdylib
  builds with declares a `rust-version` no newer than ours (else ours would be
  a claim that a `cargo update` silently broke);
* the build of this run is the minimum only if rustc is exactly that version:
  when it is newer, this says so, since then the declared minimum is not what
  was built.

Only one toolchain exists on the project's machines, so `rust-version` is the
version CI builds and tests with; older toolchains are not tried.
"""

from __future__ import annotations

import json
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def version(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split("."))


def main() -> int:
    toml = (ROOT / "Cargo.toml").read_text()
    m = re.search(r'^rust-version\s*=\s*"([0-9.]+)"', toml, re.M)
    if not m:
        print("rust_version.py: Cargo.toml declares no rust-version", file=sys.stderr)
        return 1
    ours = m.group(1)
    rustc = subprocess.run(["rustc", "--version"], capture_output=True, text=True, check=True)
    have = re.search(r"rustc ([0-9]+\.[0-9]+\.[0-9]+)", rustc.stdout).group(1)

    meta = json.loads(
        subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--locked"],
            capture_output=True,
            text=True,
            check=True,
            cwd=ROOT,
        ).stdout
    )
    packages = {p["id"]: p for p in meta["packages"]}
    nodes = {n["id"]: n for n in meta["resolve"]["nodes"]}
    root = meta["resolve"]["root"]
    # The closure of normal and build dependencies (what ships; dev-dependencies
    # only build the tests).
    shipped, todo = set(), [root]
    while todo:
        pid = todo.pop()
        if pid in shipped:
            continue
        shipped.add(pid)
        for dep in nodes[pid]["deps"]:
            if any(k["kind"] in (None, "build") for k in dep["dep_kinds"]):
                todo.append(dep["pkg"])
    too_new = [
        f"{packages[p]['name']} {packages[p]['version']} (rust-version {packages[p]['rust_version']})"
        for p in sorted(shipped - {root}, key=lambda p: packages[p]["name"])
        if packages[p].get("rust_version")
        and version(packages[p]["rust_version"]) > version(ours)
    ]
    if too_new:
        print(
            f"rust_version.py: Cargo.toml says rust-version = {ours}, but Cargo.lock has "
            + ", ".join(too_new),
            file=sys.stderr,
        )
        return 1
    need = max(
        (version(packages[p]["rust_version"]) for p in shipped - {root} if packages[p].get("rust_version")),
        default=(0,),
    )
    line = (
        f"      rust-version {ours}: built with rustc {have}; the locked dependencies need "
        f"{'.'.join(map(str, need))}"
    )
    if version(have)[:2] != version(ours)[:2]:
        line += f" (rustc {have} is not the declared minimum {ours}: the minimum is not what this run built)"
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
