#!/usr/bin/env python3
"""Independent check (h5py + numpy) of the H5MD 1.1 files haff writes.

Usage: check_h5md.py FILE [FILE...]

For each file it checks:
  - /h5md: attribute version == [1, 1]; author with a non-empty name; creator with non-empty
    name and version;
  - /parameters: dataset config is a non-empty scalar string (attribute format == "toml") and
    the attribute seed is an integer;
  - every time-dependent element (a group with a `value` dataset) under /particles,
    /observables and any root group of the application's own (H5MD allows groups beside h5md,
    particles, observables and parameters; haff writes /speed_histogram): step, time and value
    exist, step and time are 1-D, len(step) == len(time) == value.shape[0], step is an
    integer and non-decreasing, time is finite and non-decreasing, value is numeric; the
    attributes unit and reduced_unit, where present, are strings; values outside /particles
    are float (n,) or (n, w);
  - every group under /particles: box with integer attribute dimension in {2, 3}, boundary of
    that length ("periodic" or "none"), edges of that length, finite and positive: either a
    fixed dataset (d,) or a time-dependent element with value (n, d) whose rows are all equal
    (haff's box is fixed; it writes one row per frame because MDAnalysis reads the box only
    from box/edges/value); position/velocity values are float (n, N, dimension), image values
    integer (n, N, dimension), all with the same number of frames;
  - H5MD 1.1's hard links: the step and time of image and of a time-dependent box/edges are
    the same datasets as those of position; velocity's are equal to them (haff links them
    too: one clock per particles group);
  - no object carries creation/modification times (haff turns time tracking off so that files
    are byte reproducible).

Prints a short summary per good file to stdout. Every problem is printed to stderr as
"FILE: OBJECT: problem"; the exit status is 1 if any file has a problem, 2 on usage errors or
missing packages.
"""

import sys

try:
    import h5py
    import numpy as np
except ImportError as exc:  # pragma: no cover - depends on the machine
    print(f"check_h5md.py: {exc}; run scripts/setup to install h5py and numpy", file=sys.stderr)
    sys.exit(2)


class Problems:
    def __init__(self, filename):
        self.filename = filename
        self.items = []

    def add(self, obj, message):
        self.items.append(f"{self.filename}: {obj}: {message}")


def as_str(value):
    """A scalar string attribute/dataset value (bytes or str) as str, else None."""
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    if isinstance(value, (bytes, np.bytes_)):
        try:
            return bytes(value).decode("utf-8")
        except UnicodeDecodeError:
            return None
    if isinstance(value, (str, np.str_)):
        return str(value)
    return None


def is_int(dtype):
    return np.issubdtype(dtype, np.integer)


def is_float(dtype):
    return np.issubdtype(dtype, np.floating)


def attr(problems, obj, name):
    if name not in obj.attrs:
        problems.add(obj.name, f"attribute {name} is missing")
        return None
    return obj.attrs[name]


def string_attr(problems, obj, name):
    value = attr(problems, obj, name)
    if value is None:
        return None
    s = as_str(value)
    if s is None:
        problems.add(obj.name, f"attribute {name} is not a scalar string: {value!r}")
    elif not s:
        problems.add(obj.name, f"attribute {name} is empty")
    return s


def group(problems, parent, name):
    obj = parent.get(name)
    path = f"{parent.name.rstrip('/')}/{name}"
    if obj is None:
        problems.add(path, "group is missing")
        return None
    if not isinstance(obj, h5py.Group):
        problems.add(path, "is not a group")
        return None
    return obj


def check_h5md(problems, f):
    h5md = group(problems, f, "h5md")
    if h5md is None:
        return {}
    info = {}
    version = attr(problems, h5md, "version")
    if version is not None:
        v = np.asarray(version)
        if v.shape != (2,) or not is_int(v.dtype) or list(v) != [1, 1]:
            problems.add(h5md.name, f"attribute version is {version!r}, expected [1, 1]")
    author = group(problems, h5md, "author")
    if author is not None:
        info["author"] = string_attr(problems, author, "name")
    creator = group(problems, h5md, "creator")
    if creator is not None:
        info["creator"] = string_attr(problems, creator, "name")
        info["version"] = string_attr(problems, creator, "version")
    return info


def check_parameters(problems, f):
    params = group(problems, f, "parameters")
    if params is None:
        return None
    config = params.get("config")
    if not isinstance(config, h5py.Dataset):
        problems.add("/parameters/config", "dataset is missing")
    else:
        text = as_str(config[()]) if config.shape == () else None
        if text is None:
            problems.add(config.name, f"is not a scalar string dataset (shape {config.shape})")
        elif not text.strip():
            problems.add(config.name, "is empty")
        fmt = string_attr(problems, config, "format")
        if fmt is not None and fmt != "toml":
            problems.add(config.name, f"attribute format is {fmt!r}, expected 'toml'")
    seed = attr(problems, params, "seed")
    if seed is not None:
        s = np.asarray(seed)
        if s.shape != () or not is_int(s.dtype):
            problems.add(params.name, f"attribute seed is not an integer scalar: {seed!r}")
        else:
            return int(s)
    return None


def monotone(values):
    return values.size < 2 or bool(np.all(np.diff(values) >= 0))


def check_element(problems, g):
    """Checks a time-dependent element; returns the value shape (or None)."""
    datasets = {}
    for name in ("step", "time", "value"):
        obj = g.get(name)
        if not isinstance(obj, h5py.Dataset):
            problems.add(f"{g.name}/{name}", "dataset is missing")
        else:
            datasets[name] = obj
    if len(datasets) < 3:
        return None
    step, time, value = datasets["step"], datasets["time"], datasets["value"]
    ok = True
    for ds in (step, time):
        if ds.ndim != 1:
            problems.add(ds.name, f"expected a 1-D dataset, shape is {ds.shape}")
            ok = False
    if value.ndim < 1:
        problems.add(value.name, "value is a scalar dataset")
        ok = False
    if not ok:
        return None
    if not (len(step) == len(time) == value.shape[0]):
        problems.add(
            g.name,
            f"lengths differ: step {len(step)}, time {len(time)}, value {value.shape[0]}",
        )
    if not is_int(step.dtype):
        problems.add(step.name, f"dtype {step.dtype} is not an integer")
    elif not monotone(step[()]):
        problems.add(step.name, "step decreases")
    if not is_float(time.dtype):
        problems.add(time.name, f"dtype {time.dtype} is not a float")
    else:
        t = time[()]
        if not np.all(np.isfinite(t)):
            problems.add(time.name, "time is not finite")
        elif not monotone(t):
            problems.add(time.name, "time decreases")
    if not (is_int(value.dtype) or is_float(value.dtype)):
        problems.add(value.name, f"dtype {value.dtype} is not numeric")
    for ds in (time, value):
        for name in ("unit", "reduced_unit"):
            if name in ds.attrs and as_str(ds.attrs[name]) is None:
                problems.add(ds.name, f"attribute {name} is not a string")
    return value.shape


def find_elements(g):
    """Time-dependent elements below g: groups holding a `value` dataset (not descended into)."""
    found = []
    for name, obj in g.items():
        if isinstance(obj, h5py.Group):
            if isinstance(obj.get("value"), h5py.Dataset):
                found.append(obj)
            else:
                found.extend(find_elements(obj))
    return found


def check_box(problems, g):
    """Checks g/box; returns (dimension or None, the time-dependent edges element or None)."""
    bx = group(problems, g, "box")
    if bx is None:
        return None, None
    dim = attr(problems, bx, "dimension")
    if dim is None:
        return None, None
    d = np.asarray(dim)
    if d.shape != () or not is_int(d.dtype) or int(d) not in (2, 3):
        problems.add(bx.name, f"attribute dimension is {dim!r}, expected 2 or 3")
        return None, None
    d = int(d)
    boundary = attr(problems, bx, "boundary")
    if boundary is not None:
        b = np.asarray(boundary)
        names = [as_str(x) for x in b.reshape(-1)] if b.ndim == 1 else []
        if b.shape != (d,) or any(n not in ("periodic", "none") for n in names):
            problems.add(bx.name, f"attribute boundary is {boundary!r}, expected {d} of 'periodic'/'none'")
    edges = bx.get("edges")
    if isinstance(edges, h5py.Group):
        # Time-dependent: one row per frame, all equal (a fixed box).
        shape = check_element(problems, edges)
        if shape is None:
            return d, None
        value = edges["value"]
        e = value[()]
        if shape[1:] != (d,) or not is_float(value.dtype):
            problems.add(value.name, f"expected (n, {d}) floats, found shape {shape} dtype {value.dtype}")
        elif shape[0] == 0:
            problems.add(value.name, "no rows: the box is not known")
        elif not (np.all(np.isfinite(e)) and np.all(e > 0)):
            problems.add(value.name, f"edges must be finite and positive: {e}")
        elif not np.all(e == e[0]):
            problems.add(value.name, "the box changes between frames (haff writes a fixed box)")
        return d, edges
    if not isinstance(edges, h5py.Dataset):
        problems.add(f"{bx.name}/edges", "is missing")
    else:
        e = edges[()]
        if edges.shape != (d,) or not is_float(edges.dtype):
            problems.add(edges.name, f"expected {d} floats, found shape {edges.shape} dtype {edges.dtype}")
        elif not (np.all(np.isfinite(e)) and np.all(e > 0)):
            problems.add(edges.name, f"edges must be finite and positive: {e}")
    return d, None


def check_particles(problems, f, summary):
    particles = f.get("particles")
    if particles is None:
        return
    if not isinstance(particles, h5py.Group):
        problems.add("/particles", "is not a group")
        return
    for name, g in particles.items():
        if not isinstance(g, h5py.Group):
            problems.add(f"/particles/{name}", "is not a group")
            continue
        d, box_edges = check_box(problems, g)
        parts = []
        n_particles = set()
        fields = {}
        for member, obj in g.items():
            if member == "box" or not isinstance(obj, h5py.Group):
                continue
            for el in [obj] if isinstance(obj.get("value"), h5py.Dataset) else find_elements(obj):
                shape = check_element(problems, el)
                if shape is not None:
                    fields[el.name.rsplit("/", 1)[-1]] = (el, shape)
        # One clock: position's step/time (else the first field's) shared by hard links.
        clock_name = next((n for n in ("position", "image", "velocity") if n in fields), None)
        if clock_name is not None:
            clock = fields[clock_name][0]
            linked = [(n, el) for n, (el, _) in fields.items() if n != clock_name]
            if box_edges is not None:
                linked.append(("box/edges", box_edges))
            for n, el in linked:
                for ds in ("step", "time"):
                    if el.get(ds) is None or el[ds] == clock[ds]:
                        continue
                    if n in ("image", "box/edges"):
                        problems.add(f"{el.name}/{ds}", f"is not a hard link to {clock.name}/{ds} "
                                     "(H5MD 1.1 requires one for image and a time-dependent box)")
                    elif not np.array_equal(el[ds][()], clock[ds][()]):
                        problems.add(f"{el.name}/{ds}", f"differs from {clock.name}/{ds} "
                                     "(haff samples all fields at the same frames)")
            frames = {n: shape[0] for n, (_, shape) in fields.items()}
            if box_edges is not None:
                frames["box/edges"] = box_edges["value"].shape[0]
            if len(set(frames.values())) > 1:
                problems.add(g.name, f"fields disagree on the number of frames: {frames}")
        for field, (el, shape) in fields.items():
            value = el["value"]
            if field in ("position", "velocity", "image"):
                if len(shape) != 3 or (d is not None and shape[2] != d):
                    problems.add(value.name, f"shape {shape} is not (n, N, {d})")
                else:
                    n_particles.add(shape[1])
                want_float = field != "image"
                if want_float and not is_float(value.dtype):
                    problems.add(value.name, f"dtype {value.dtype} is not a float")
                if not want_float and not is_int(value.dtype):
                    problems.add(value.name, f"dtype {value.dtype} is not an integer")
            parts.append(f"{field} {shape[0]} frames")
        if len(n_particles) > 1:
            problems.add(g.name, f"fields disagree on the number of particles: {sorted(n_particles)}")
        n = next(iter(n_particles)) if n_particles else "?"
        box = "time-dependent box" if box_edges is not None else "fixed box"
        summary.append(f"particles/{name} (N={n}, d={d}, {box}): " + (", ".join(parts) or "no fields"))


H5MD_ROOTS = ("h5md", "particles", "observables", "parameters")


def check_observables(problems, f, summary, root="observables"):
    """The elements under /ROOT (observables, or a root group of the application's own): each
    a time-dependent element of float values (n,) or (n, w)."""
    obs = f.get(root)
    if obs is None:
        return
    if not isinstance(obs, h5py.Group):
        problems.add(f"/{root}", "is not a group")
        return
    parts = []
    for el in find_elements(obs):
        shape = check_element(problems, el)
        if shape is None:
            continue
        if len(shape) > 2:
            problems.add(el["value"].name, f"shape {shape} is neither (n,) nor (n, w)")
        if not is_float(el["value"].dtype):
            problems.add(el["value"].name, f"dtype {el['value'].dtype} is not a float")
        name = el.name[len(f"/{root}/"):]
        parts.append(f"{name} {shape[0]}" + (f"x{shape[1]}" if len(shape) == 2 else ""))
    summary.append(f"{root}: " + (", ".join(parts) or "none"))


def check_no_timestamps(problems, f):
    objects = [f]

    def visit(_name, obj):
        objects.append(obj)

    f.visititems(visit)
    for obj in objects:
        info = h5py.h5o.get_info(obj.id)
        if info.ctime or info.mtime or info.atime or info.btime:
            problems.add(obj.name, "object header stores time stamps (time tracking is on)")


def check_file(filename):
    problems = Problems(filename)
    summary = []
    try:
        f = h5py.File(filename, "r")
    except OSError as exc:
        problems.add("file", f"cannot open: {exc}")
        return problems, summary
    with f:
        info = check_h5md(problems, f)
        seed = check_parameters(problems, f)
        check_particles(problems, f, summary)
        check_observables(problems, f, summary)
        for root in sorted(set(f.keys()) - set(H5MD_ROOTS)):
            check_observables(problems, f, summary, root)
        check_no_timestamps(problems, f)
    head = f"H5MD 1.1 by {info.get('creator')} {info.get('version')}, seed {seed}"
    return problems, [head, *summary]


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    failed = False
    for filename in argv[1:]:
        problems, summary = check_file(filename)
        if problems.items:
            failed = True
            for item in problems.items:
                print(item, file=sys.stderr)
        else:
            print(f"{filename}: OK: " + "; ".join(summary))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
