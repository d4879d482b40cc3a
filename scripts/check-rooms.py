"""Checks the rooms of dexlfd-imitation (ARCHITECTURE.md, the table between the
"imitation-rooms" markers): every file under imitation/src/<room>/ names (`crate::<room>`,
in code, not in comments) only its own room and the rooms its row allows. The crate root's
re-exports (`crate::TrainError`, ...) count as the room that defines them (imitation/src/lib.rs)."""
import os
import re
import sys

root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
arch = open(os.path.join(root, "ARCHITECTURE.md")).read()
table = arch.split("<!-- imitation-rooms:start -->")[1].split("<!-- imitation-rooms:end -->")[0]
allowed = {}
for line in table.splitlines():
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    if len(cells) == 2 and cells[0].startswith("`"):
        room = cells[0].strip("`")
        allowed[room] = {room} | {c.strip().strip("`") for c in cells[1].split(",") if c.strip() != "—"}
if not allowed:
    sys.exit("check-rooms: no imitation-rooms table in ARCHITECTURE.md")

src = os.path.join(root, "imitation", "src")
lib = open(os.path.join(src, "lib.rs")).read()
# `pub use crate::core::error::TrainError;`, `pub use methods::{Builtin, Ctx, Method};`
reexport = {}
for m in re.finditer(r"pub use (?:crate::)?([a-z_]+)::[^;{]*?(?:\{([^}]*)\}|([A-Za-z_]+));", lib):
    names = m.group(2).split(",") if m.group(2) else [m.group(3)]
    for n in names:
        reexport[n.strip()] = m.group(1)
for room in sorted(set(re.findall(r"^pub mod ([a-z_]+);", lib, re.M)) - set(allowed)):
    sys.exit(f"check-rooms: imitation/src/lib.rs declares room `{room}`, which ARCHITECTURE.md's table lacks")


def named(code):
    """The rooms a line of code names through `crate::`."""
    out = []
    for m in re.finditer(r"crate::(\{[^}]*\}|[A-Za-z_]+)", code):
        items = m.group(1).strip("{}").split(",") if m.group(1).startswith("{") else [m.group(1)]
        for it in items:
            first = it.strip().split("::")[0]
            out.append(reexport.get(first, first))
    return out


bad = 0
for room in sorted(allowed):
    for dirpath, _, files in os.walk(os.path.join(src, room)):
        for fn in sorted(files):
            if not fn.endswith(".rs"):
                continue
            path = os.path.join(dirpath, fn)
            rel = os.path.relpath(path, root)
            for no, line in enumerate(open(path), 1):
                code = line.split("//")[0]
                for target in named(code):
                    if target in allowed and target not in allowed[room]:
                        print(f"check-rooms: {rel}:{no}: room `{room}` uses `{target}`, which ARCHITECTURE.md does not allow")
                        bad += 1
stray = [f for f in os.listdir(src) if f.endswith(".rs") and f != "lib.rs"]
if stray:
    print(f"check-rooms: files outside the rooms in imitation/src: {', '.join(sorted(stray))}")
    bad += 1
if bad:
    sys.exit(1)
print(f"check-rooms: the {len(allowed)} rooms of dexlfd-imitation follow ARCHITECTURE.md")
