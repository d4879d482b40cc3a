"""dexlfd's rerun recordings through the rerun-sdk package of the virtual environment.

The viewer crate (viewer/src/stream.rs) decides what to log and sends it here in batches of
plain commands; this module turns them into rerun-sdk calls:

- ("seq", timeline, int) and ("dur", timeline, seconds): the current time on a timeline;
- ("log", entity, static, kind, {field: value}): `rr.<kind>(**fields)` logged at the
  current time (kind "ViewCoordinates.RIGHT_HAND_Z_UP" and the like name a constant);
- ("blueprint", json, make_active, make_default): a blueprint (`blueprint_of`).

A stream opened with columns=True (a recording written to a file) keeps the temporal
Scalars and Transform3D rows of each entity and sends them as columns at flush: one
`send_columns` per entity instead of one `log` per row (rerun-sdk 0.36 spends about 0.1-0.3 ms
on each `log`).
"""

import json

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

# Kinds kept as columns in a file recording, and their fields that hold a batch per row.
COLUMN_KINDS = {"Scalars": {"scalars"}, "Transform3D": set()}


def archetype(kind, fields):
    obj = rr
    for part in kind.split("."):
        obj = getattr(obj, part)
    if "." in kind:
        return obj
    return obj(**fields)


class Stream:
    """One recording stream and its sink; `apply` takes batches of commands."""

    def __init__(self, app_id, sink, target, columns):
        self.rec = rr.RecordingStream(app_id)
        if sink == "save":
            self.rec.save(target)
        elif sink == "connect":
            if target:
                self.rec.connect_grpc(target)
            else:
                self.rec.connect_grpc()
        elif sink != "memory":
            raise ValueError(f"unknown sink {sink!r}")
        self.columns = columns
        self.times = {}
        self.groups = {}

    def apply(self, cmds):
        rec = self.rec
        for c in cmds:
            op = c[0]
            if op == "seq":
                self.times[c[1]] = ("sequence", c[2])
                rec.set_time(c[1], sequence=c[2])
            elif op == "dur":
                self.times[c[1]] = ("duration", c[2])
                rec.set_time(c[1], duration=c[2])
            elif op == "log":
                _, entity, static, kind, fields = c
                if self.columns and not static and kind in COLUMN_KINDS:
                    self._keep(entity, kind, fields)
                else:
                    rec.log(entity, archetype(kind, fields), static=static)
            elif op == "blueprint":
                rec.send_blueprint(
                    blueprint_of(json.loads(c[1])), make_active=c[2], make_default=c[3]
                )
            else:
                raise ValueError(f"unknown command {op!r}")

    def _keep(self, entity, kind, fields):
        timelines = tuple(sorted(self.times))
        key = (entity, kind, tuple(sorted(fields)), timelines)
        rows = self.groups.get(key)
        if rows is None:
            rows = self.groups[key] = ([], {f: [] for f in fields})
        rows[0].append(tuple(self.times[t] for t in timelines))
        for f, v in fields.items():
            rows[1][f].append(v)

    def send_columns(self):
        for (entity, kind, _, timelines), (times, cols) in self.groups.items():
            indexes = []
            for i, t in enumerate(timelines):
                what = times[0][i][0]
                indexes.append(rr.TimeColumn(t, **{what: [row[i][1] for row in times]}))
            batch = COLUMN_KINDS[kind]
            lengths = None
            values = {}
            for f, v in cols.items():
                if f in batch:
                    lengths = [len(x) for x in v]
                    values[f] = np.asarray([y for x in v for y in x], dtype=np.float64)
                else:
                    values[f] = np.asarray(v)
            columns = getattr(rr, kind).columns(**values)
            if lengths is not None and any(n != 1 for n in lengths):
                columns = columns.partition(lengths)
            self.rec.send_columns(entity, indexes=indexes, columns=columns)
        self.groups.clear()

    def flush(self):
        self.send_columns()
        self.rec.flush()


def view_of(d):
    kw = {"origin": d["origin"], "name": d["name"]}
    eye = d.get("eye")
    if eye:
        kw["eye_controls"] = rrb.EyeControls3D(
            position=eye["position"], look_target=eye["look_target"], eye_up=eye["up"]
        )
    return getattr(rrb, d["kind"])(**kw)


def part_of(d):
    kind = d["kind"]
    if kind in ("Horizontal", "Vertical", "Tabs"):
        kw = {}
        if d.get("name"):
            kw["name"] = d["name"]
        if d.get("shares"):
            kw["column_shares" if kind == "Horizontal" else "row_shares"] = d["shares"]
        return getattr(rrb, kind)(*[part_of(c) for c in d["children"]], **kw)
    return view_of(d)


def blueprint_of(d):
    """A blueprint from the viewer crate's JSON: the root container or view, the side panels
    collapsed (a recording opens on its views)."""
    return rrb.Blueprint(
        part_of(d["root"]),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed"),
    )
