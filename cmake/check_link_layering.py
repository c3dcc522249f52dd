#!/usr/bin/env python3
"""The module map at link time: every dynid symbol a module library leaves undefined must be
defined by the module itself or by a module it reaches through its row of
cmake/CheckLayering.cmake (the modules of the row, theirs, and so on: an allowed module's
header may call what its own row allows, inline or through `using`).

The include check (CheckLayering.cmake) sees #include lines; this one sees calls, so a
function declared by hand or reached through a header of an allowed module that is defined in
a forbidden one is caught too. Static libraries link in any order that happens to resolve, so
the final program's link alone would not catch it.

Usage: check_link_layering.py CHECK_LAYERING_CMAKE LIB_DIR     (exit 1 names each violation)
"""
import pathlib
import re
import subprocess
import sys


def read_map(path):
    uses = {}
    for m in re.finditer(r"^set\(uses_([a-z_]+)\s*([^)]*)\)", path.read_text(), re.M):
        name, row = m.group(1), m.group(2).replace('"', "").split()
        if name != "runtime_header_only":
            uses[name] = set(row)
    return uses


def closure(uses):
    """What each module reaches: its row and, through the inline code of their headers, theirs."""
    reach = {}
    for module in uses:
        seen, todo = set(), [module]
        while todo:
            m = todo.pop()
            for u in uses.get(m, ()):
                if u not in seen:
                    seen.add(u)
                    todo.append(u)
        reach[module] = seen
    return reach


def symbols(lib):
    """(defined, undefined) C++ symbols of namespace dynid in a static library."""
    out = subprocess.run(["nm", "-C", "--no-sort", str(lib)], check=True, capture_output=True,
                         text=True).stdout
    defined, undefined = set(), set()
    for line in out.splitlines():
        parts = line.split(None, 2)
        if len(parts) == 2 and parts[0] == "U":
            kind, name = "U", parts[1]
        elif len(parts) == 3:
            kind, name = parts[1], parts[2]
        else:
            continue
        if not name.startswith("dynid::") and "dynid::" not in name.split("(")[0]:
            continue
        (undefined if kind == "U" else defined).add(name)
    return defined, undefined


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    uses = read_map(pathlib.Path(sys.argv[1]))
    libs = {p.name[len("libdynid_"):-2]: p for p in pathlib.Path(sys.argv[2]).glob("libdynid_*.a")}
    missing = sorted(set(uses) - set(libs))
    if missing:
        print(f"check_link_layering: no library for module(s) {', '.join(missing)} in "
              f"{sys.argv[2]}", file=sys.stderr)
        return 2
    table = {m: symbols(libs[m]) for m in uses}
    reach = closure(uses)
    violations = []
    for module, (defined, undefined) in sorted(table.items()):
        allowed = reach[module] | {module}
        for name in sorted(undefined - defined):
            if any(name in table[a][0] for a in allowed if a in table):
                continue
            owners = [m for m in table if name in table[m][0]]
            if owners:  # defined nowhere: a system or inline symbol, not a layering question
                violations.append(f"  {module} calls {name}, defined in {', '.join(owners)}; "
                                  f"{module} may use only {', '.join(sorted(allowed))}")
    if violations:
        print("The module map (docs/architecture.md) is broken at link time:\n" +
              "\n".join(violations), file=sys.stderr)
        return 1
    print(f"check_link_layering: {len(table)} module libraries, no call outside the map")
    return 0


if __name__ == "__main__":
    sys.exit(main())
