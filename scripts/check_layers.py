#!/usr/bin/env python3
"""Fails when a folder includes a higher layer (ARCHITECTURE.md's layer table is the source of truth).

Usage: check_layers.py [SOURCE_DIR]     scan the library folders, print each violation, exit 1 if any
       check_layers.py --self-test      check the rules on a made-up tree (exit 1 if the checker is broken)

Rules, read from the "| layer | folder | library | ..." table of ARCHITECTURE.md:
  * a row with a numeric layer is a layer of the measuring chain: its folder includes only its own folder
    and folders of LOWER layer numbers;
  * a row with layer "—" whose library column names a `rivermetry_*` library is a support library outside
    the chain (testing/): it may include every layer below the highest one (apps/), and no layered folder
    may include it;
  * other "—" rows (fuzz/, bench/: programs, not libraries) are not scanned;
  * a quoted include `#include "x/..."` of a folder that is not in the table is a violation too (keeps the
    table complete).
Only `#include "folder/..."` lines of the folders' own .h/.cc files are read (not tests/ or bench/).
"""
import os
import re
import sys
import tempfile

INCLUDE = re.compile(r'^\s*#\s*include\s*"([^"/]+)/[^"]*"')


def parse_layers(architecture_md):
    """Returns {folder: layer}; layer is an int, or None for a support library outside the chain."""
    folders = {}
    in_table = False
    with open(architecture_md, encoding="utf-8") as f:
        for line in f:
            cells = [c.strip() for c in line.strip().strip("|").split("|")] if line.lstrip().startswith("|") else []
            if len(cells) >= 3 and cells[0] == "layer" and cells[1] == "folder":
                in_table = True
                continue
            if not in_table:
                continue
            if not cells:
                break  # end of the table
            if set(cells[0]) <= set("-: "):
                continue  # the |---|---| separator
            m = re.fullmatch(r"`([A-Za-z0-9_]+)/`", cells[1])
            if not m:
                raise SystemExit(f"{architecture_md}: layer table row without a `folder/` cell: {line.strip()}")
            folder = m.group(1)
            if re.fullmatch(r"\d+", cells[0]):
                folders[folder] = int(cells[0])
            elif "rivermetry_" in cells[2]:
                folders[folder] = None  # support library outside the chain
            # else: programs (fuzz/, bench/), not scanned
    if not any(isinstance(v, int) for v in folders.values()):
        raise SystemExit(f"{architecture_md}: no layer table found (a '| layer | folder | library |' header)")
    return folders


def describe(folder, folders):
    layer = folders.get(folder, "?")
    return f"{folder}/ (layer {layer if layer is not None else '— (support library)'})"


def violations(root, folders):
    top = max(v for v in folders.values() if isinstance(v, int))
    found = []
    for folder in sorted(folders):
        layer = folders[folder]
        d = os.path.join(root, folder)
        if not os.path.isdir(d):
            found.append(f"{folder}/: in the layer table but not in the source tree")
            continue
        for name in sorted(os.listdir(d)):
            if not name.endswith((".h", ".cc")):
                continue
            path = os.path.join(d, name)
            with open(path, encoding="utf-8", errors="replace") as f:
                for lineno, line in enumerate(f, 1):
                    m = INCLUDE.match(line)
                    if not m or m.group(1) == folder:
                        continue
                    inc = m.group(1)
                    where = f"{folder}/{name}:{lineno}"
                    if inc not in folders:
                        found.append(f"{where}: includes {inc}/, which is not in ARCHITECTURE.md's layer table")
                        continue
                    inc_layer = folders[inc]
                    if inc_layer is None:
                        if layer is not None:
                            found.append(f"{where}: {describe(folder, folders)} includes the support library "
                                         f"{describe(inc, folders)}; only tests/ and bench/ may")
                    elif layer is None:
                        if inc_layer >= top:
                            found.append(f"{where}: support library {describe(folder, folders)} includes "
                                         f"{describe(inc, folders)}; it may include only layers below {top}")
                    elif inc_layer >= layer:
                        found.append(f"{where}: {describe(folder, folders)} includes {describe(inc, folders)}; "
                                     f"a folder includes only lower layers")
    return found


def self_test():
    """A made-up tree with one violation of each kind and a few allowed includes."""
    md = """# x

| layer | folder | library | owns |
|---|---|---|---|
| 0 | `base/` | rivermetry_base | a |
| 1 | `mid/` | rivermetry_mid | b |
| 2 | `app/` | `x` binary | c |
| — | `support/` | rivermetry_support | d |
| — | `progs/` | one program per module | e |

after the table
"""
    files = {
        "base/a.h": '#include "base/b.h"\n#include <vector>\n',
        "base/bad.cc": '#include "mid/m.h"\n',                   # 0 includes 1: violation
        "mid/m.h": '#include "base/a.h"\n',
        "mid/bad.cc": '// x\n  #  include "support/s.h"\n',      # layer includes support: violation
        "mid/unknown.cc": '#include "elsewhere/e.h"\n',          # folder not in the table: violation
        "app/main.cc": '#include "mid/m.h"\n#include "base/a.h"\n',
        "support/s.h": '#include "mid/m.h"\n#include "base/a.h"\n',
        "support/bad.cc": '#include "app/main.h"\n',             # support includes the top layer: violation
        "progs/p.cc": '#include "app/main.h"\n',                 # not scanned
    }
    with tempfile.TemporaryDirectory() as root:
        with open(os.path.join(root, "ARCHITECTURE.md"), "w", encoding="utf-8") as f:
            f.write(md)
        for rel, text in files.items():
            os.makedirs(os.path.join(root, os.path.dirname(rel)), exist_ok=True)
            with open(os.path.join(root, rel), "w", encoding="utf-8") as f:
                f.write(text)
        folders = parse_layers(os.path.join(root, "ARCHITECTURE.md"))
        expected_folders = {"base": 0, "mid": 1, "app": 2, "support": None}
        got = violations(root, folders)
    ok = True
    if folders != expected_folders:
        print(f"self-test FAILED: parsed {folders}, want {expected_folders}")
        ok = False
    want = ["base/bad.cc:1", "mid/bad.cc:2", "mid/unknown.cc:1", "support/bad.cc:1"]
    got_where = [g.split(": ")[0] for g in got]
    if got_where != want:
        print("self-test FAILED: violations\n  " + "\n  ".join(got) + f"\nwant at {want}")
        ok = False
    print("self-test " + ("passed" if ok else "FAILED"))
    return 0 if ok else 1


def main(argv):
    if len(argv) > 1 and argv[1] == "--self-test":
        return self_test()
    root = argv[1] if len(argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    folders = parse_layers(os.path.join(root, "ARCHITECTURE.md"))
    found = violations(root, folders)
    order = sorted(folders, key=lambda k: (folders[k] is None, folders[k] or 0))
    print("layers: " + ", ".join(describe(k, folders) for k in order))
    for v in found:
        print(v)
    if found:
        print(f"{len(found)} layer violation(s): see ARCHITECTURE.md, Layers")
        return 1
    print("layers clean")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
