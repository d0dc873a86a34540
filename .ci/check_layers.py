#!/usr/bin/env python3
"""Imports run one way: no file of src/ uses a module declared after it, and none forms a cycle.

The order is the order of the `mod` lines: in `src/lib.rs` (model, scene, simd, pipeline,
teach) and in each folder's `mod.rs` (for `pipeline/`, the frame order: vertex, clip,
setup, ...). A file may use
- a module declared before its own (or before an ancestor of its own) in a common folder;
- its own descendants, or the `mod.rs` of a folder it is inside.
It may not use a later module. A folder's `mod.rs` and its files may use each other in one
direction only (any cycle fails). Comments are not read: a doc link is not an import. `src/main.rs` is the
program built on the library and may use anything.

    python3 .ci/check_layers.py          # exit 1 and one line per violation

Also fails on any cycle among files, whatever the order says.
"""

import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")


def module_files():
    """{module path tuple: file} for every .rs file of the library."""
    mods = {}
    for dirpath, _, files in os.walk(ROOT):
        for f in files:
            if not f.endswith(".rs"):
                continue
            rel = os.path.relpath(os.path.join(dirpath, f), ROOT)
            parts = rel[:-3].split(os.sep)
            if parts == ["main"]:
                continue
            if parts[-1] in ("mod", "lib"):
                parts = parts[:-1]
            mods[tuple(parts)] = os.path.join(dirpath, f)
    return mods


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    out = []
    for line in text.splitlines():
        # A `//` outside a string literal starts a comment (strings with `//` are rare here:
        # drop the comment only where the quotes before it balance).
        i = line.find("//")
        while i >= 0 and line[:i].count('"') % 2 == 1:
            i = line.find("//", i + 2)
        out.append(line if i < 0 else line[:i])
    return "\n".join(out)


def declared_order(text):
    """The names of the `mod` lines of a file, in order."""
    return re.findall(r"^\s*(?:#\[[^\]]*\]\s*)*(?:pub(?:\([^)]*\))?\s+)?mod\s+(\w+)\s*[;{]", text, re.M)


def paths_used(text, children):
    """Every `crate::a::b...` path (and `super::`, `self::`), with `use crate::{a::{b, c}, d}`
    groups expanded, and `use child::...` of the file's own child modules."""
    found = []

    def group(s, i, prefix):
        # s[i] == '{'; returns the index after the matching '}'.
        depth, start, j = 0, i + 1, i
        items, cur = [], ""
        while j < len(s):
            c = s[j]
            if c == "{":
                depth += 1
                if depth > 1:
                    cur += c
            elif c == "}":
                depth -= 1
                if depth == 0:
                    items.append(cur)
                    break
                cur += c
            elif c == "," and depth == 1:
                items.append(cur)
                cur = ""
            else:
                cur += c
            j += 1
        for it in items:
            it = it.strip()
            if not it:
                continue
            k = it.find("{")
            if k >= 0:
                head = [p for p in it[:k].split("::") if p]
                group(it, k, prefix + head)
            else:
                found.append(prefix + [p.strip() for p in it.split(" as ")[0].split("::") if p.strip()])
        return j + 1

    # Inline modules (`mod tests { ... }`): where each opens and closes, so that `super::`
    # inside one means the file's own module.
    spans, stack, depth = [], [], 0
    for t in re.finditer(r"\bmod\s+\w+\s*\{|[{}]", text):
        if t.group(0).startswith("mod"):
            depth += 1
            stack.append((t.start(), depth))
        elif t.group(0) == "{":
            depth += 1
        else:
            if stack and stack[-1][1] == depth:
                spans.append((stack.pop()[0], t.start()))
            depth -= 1

    def inline_depth(pos):
        return sum(1 for a, b in spans if a < pos < b)

    for m in re.finditer(r"\b(crate|super|self)((?:::\w+)*)::(\{)?", text):
        head = [m.group(1)] + [p for p in m.group(2).split("::") if p]
        # `super` inside an inline module first leaves that module.
        for _ in range(inline_depth(m.start())):
            if head[0] == "super":
                head = ["self"] + head[1:]
                if len(head) > 1 and head[1] == "super":
                    head = ["super"] + head[2:]
                    continue
            break
        if m.group(3):
            group(text, m.end() - 1, head)
        else:
            rest = re.match(r"(\w+(?:::\w+)*)", text[m.end():])
            found.append(head + (rest.group(1).split("::") if rest else []))
    # `use child::...` of a module declared in this file.
    for m in re.finditer(r"^\s*(?:pub(?:\([^)]*\))?\s+)?use\s+(\w+)::", text, re.M):
        if m.group(1) in children:
            found.append(["self", m.group(1)])
    return found


def absolute(path, module, is_folder):
    """A `crate::`/`super::`/`self::` path as a path from the crate root."""
    base = list(module) if is_folder else list(module[:-1])
    # `self` is the file's own module; `super` its parent.
    own = list(module)
    if path[0] == "crate":
        return path[1:]
    cur = own
    rest = path
    while rest and rest[0] in ("self", "super"):
        if rest[0] == "super":
            cur = cur[:-1]
        rest = rest[1:]
    del base
    return cur + rest


def main():
    mods = module_files()
    texts = {m: strip_comments(open(f, encoding="utf-8").read()) for m, f in mods.items()}
    order = {m: declared_order(texts[m]) for m in mods}

    def resolve(path):
        for n in range(len(path), 0, -1):
            if tuple(path[:n]) in mods:
                return tuple(path[:n])
        return None

    def rank(parent, name):
        names = order.get(parent, [])
        return names.index(name) if name in names else None

    errors, edges = [], {m: set() for m in mods}
    for m, text in texts.items():
        for path in paths_used(text, order[m]):
            path = absolute(path, m, mods[m].endswith(("mod.rs", "lib.rs")))
            target = resolve(path)
            if target is None or target == m or target == ():
                continue
            edges[m].add(target)
            if target[: len(m)] == m or m[: len(target)] == target:
                continue  # a descendant, or the folder's own mod.rs: only cycles can be wrong
            k = 0
            while k < min(len(m), len(target)) and m[k] == target[k]:
                k += 1
            parent = m[:k]
            a, b = rank(parent, m[k]), rank(parent, target[k])
            if a is None or b is None:
                errors.append(f"{mods[m]}: cannot order {m[k]} and {target[k]} (no `mod` line)")
            elif b > a:
                errors.append(
                    f"{mods[m]}: uses {'::'.join(path)}, a later module ({target[k]} is declared after {m[k]})"
                )

    # Cycles among files, every edge counted (a folder's mod.rs may use its files, or its
    # files may use it, not both).
    graph = edges
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cyc = stack[stack.index(t):] + [t]
                errors.append("cycle: " + " -> ".join("::".join(c) or "crate" for c in cyc))
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)

    for e in sorted(set(errors)):
        print(e)
    print(f"check_layers: {len(mods)} files, {sum(len(v) for v in edges.values())} imports, {len(set(errors))} problems")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
