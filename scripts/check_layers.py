#!/usr/bin/env python3
"""The layering of src/: which module may import which, and no import circle.

Reads every `crate::...`, `super::...` and `self::...` path in the non-test
code of src/ (a file's `#[cfg(test)]` tail is skipped), resolves each to the
file of the module it names, and fails (exit 1) on
* an import from a layer to one it may not use (table LAYERS: the model-free
  core names no model and no adapter; the FMI glue names no FMU and not the C
  API; the models name no adapter), and
* a circle of imports among files, edges along the module tree (a module and
  its own submodules) left out: they are one unit.
`--report` prints the edges too. Run by scripts/test.sh.
"""
import re
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"

CORE = {"error", "linalg", "csv", "task_model", "trajectory", "resolver", "control_loop", "model_scale"}
LAYER_OF = {m: "core" for m in CORE}
LAYER_OF.update({"planar": "planar", "spatial": "spatial", "ffi": "ffi", "fmi": "fmi",
                 "fmus": "fmus", "cli": "cli", "lib": "root", "main": "root"})
# May import (besides itself).
LAYERS = {
    "core": {"core"},
    "planar": {"core"},
    "spatial": {"core"},
    "fmi": {"core"},
    "fmus": {"core", "planar", "spatial", "fmi"},
    "ffi": {"core", "planar", "spatial"},
    "cli": {"core", "planar", "spatial", "ffi", "fmi", "fmus"},
    "root": set(LAYER_OF.values()),
}


def module_of(path):
    rel = path.relative_to(SRC).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "mod":
        parts = parts[:-1]
    if parts in (["lib"], ["main"]):
        return []
    return parts


def file_of(parts):
    """The file of the longest prefix of `parts` that is a module."""
    for k in range(len(parts), 0, -1):
        base = SRC.joinpath(*parts[:k])
        for cand in (base.with_suffix(".rs"), base / "mod.rs"):
            if cand.exists():
                return cand, parts[:k]
    return None, []


def code(text):
    m = re.search(r"^#\[cfg\(test\)\]\s*\n\s*(pub(\(crate\))? )?mod \w+ \{", text, re.M)
    if m:
        text = text[: m.start()]
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return "\n".join(l.split("//")[0] if "\"" not in l else l for l in text.splitlines()
                     if not l.lstrip().startswith("//"))


def expand(tree):
    """`a::{b, c::{d}}` -> ['a::b', 'a::c::d']."""
    tree = tree.replace(" ", "").replace("\n", "")
    out, depth, start, head = [], 0, 0, None
    i = tree.find("{")
    if i < 0:
        return [tree]
    head, body = tree[:i], tree[i + 1: tree.rfind("}")]
    parts, cur = [], ""
    for ch in body:
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    for p in parts:
        if p:
            out += [head + q for q in expand(p)]
    return out


def paths(text):
    text = code(text)
    found = []
    for m in re.finditer(r"\buse\s+([^;]+);", text):
        found += expand(m.group(1))
    for m in re.finditer(r"\b((?:crate|super|self)(?:::\w+)+)", text):
        found.append(m.group(1))
    return found


def resolve(mod, is_dir_module, p):
    segs = [s for s in p.split("::") if s]
    if not segs:
        return None
    if segs[0] == "crate":
        base, rest = [], segs[1:]
    elif segs[0] in ("super", "self"):
        base = list(mod) if is_dir_module or segs[0] == "self" else list(mod[:-1])
        rest = segs[1:]
        if segs[0] == "super" and is_dir_module:
            base = base[:-1]
        while rest and rest[0] == "super":
            base, rest = base[:-1], rest[1:]
        if segs[0] == "self" and not is_dir_module:
            base = list(mod)
    else:
        return None
    rest = [s.split(" as ")[0] for s in rest if s not in ("*", "self")]
    f, parts = file_of(base + rest)
    return (f, parts) if f else None


def main():
    files = sorted(p for p in SRC.rglob("*.rs") if p.name != "tests.rs" and "tests" not in p.parts)
    edges = {}
    bad = []
    for f in files:
        mod = module_of(f)
        is_dir = f.name == "mod.rs" or not mod
        targets = set()
        for p in paths(f.read_text()):
            r = resolve(mod, is_dir, p)
            if not r:
                continue
            g, parts = r
            if g == f:
                continue
            # Along the module tree: a module and its submodules are one unit.
            if parts[: len(mod)] == mod or mod[: len(parts)] == parts:
                continue
            targets.add(g)
            la = LAYER_OF.get(mod[0] if mod else "lib", "root")
            lb = LAYER_OF.get(parts[0], "root")
            if la != lb and lb not in LAYERS[la]:
                bad.append(f"upward import: {f.relative_to(SRC)} ({la}) -> {g.relative_to(SRC)} ({lb})")
        edges[f] = targets
    # Circles: strongly connected components of more than one file.
    index, low, stack, on, sccs, n = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(comp)

    sys.setrecursionlimit(10000)
    for v in edges:
        if v not in index:
            visit(v)
    for c in sccs:
        bad.append("import circle: " + " <-> ".join(sorted(str(x.relative_to(SRC)) for x in c)))
    if "--report" in sys.argv:
        for f, ts in edges.items():
            for t in sorted(ts):
                print(f"{f.relative_to(SRC)} -> {t.relative_to(SRC)}")
    for b in sorted(set(bad)):
        print(b)
    print(f"check_layers: {len(files)} files, {sum(len(t) for t in edges.values())} imports, "
          f"{len(set(bad))} problem(s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
