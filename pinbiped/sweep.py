"""Parameter sweeps: a grid or random sample over robot parameters (parametric URDFs), controller
parameters, slope and initial states, evaluated chunk by chunk with the batched simulator, on
local processes or a Dask cluster, results appended as they complete and resumable.

The spec is described in :mod:`pinbiped.sweep_spec`, the result folder (a Parquet dataset that
pandas, pyarrow and Dask read in one call) in :mod:`pinbiped.sweep_store`.
"""

from __future__ import annotations

import contextlib
import enum
import hashlib
import importlib
import json
import tempfile
from pathlib import Path

import numpy as np

from . import validate
from .errors import PinbipedError
from .metrics import walked
from .sweep_spec import MAX_POINTS, SweepSpec, load_sweep, parse_sweep
from .sweep_store import (
    COLUMNS,
    NUMERIC,
    OWN_FILES,
    FolderLock,
    load_results,
    part_ids,
    part_path,
    part_problem,
    read_meta,
    remove_stale_temporaries,
    write_meta,
    write_part,
)
from .workers import check_scheduler, run_dask, run_local
from .workers import dask_client as _dask_client

__all__ = ["SweepSpec", "load_sweep", "parse_sweep", "load_results", "run_sweep", "evaluate_chunk", "summary", "plot_results", "MAX_POINTS"]

MAX_WORKERS = 1024  # local processes or Dask workers a sweep asks for at most


FACTORIES = ("pinbiped.controllers.registry:make_batch",)  # the batch controller factories a spec may name
# (another package's controllers register under the entry-point group "pinbiped.controllers" and are built by name through it)


# ---------------------------------------------------------------------- evaluating a chunk
def _robot_params(spec: SweepSpec, point: dict) -> dict | None:
    if not isinstance(spec.robot, dict):
        return None
    params = {k: v for k, v in spec.robot.items() if k != "kind"}
    params.update({k.split(".", 1)[1]: v for k, v in point.items() if k.startswith("robot.")})
    if "N" in params:
        params["N"] = int(params["N"])
    return params


def _robot(spec: SweepSpec, params: dict | None, slope, workdir: str):
    from .parametric import write_robot
    from .robot import Biped

    if params is None:
        return Biped.from_urdf(spec.robot, slope=slope)
    key = hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:12]
    path, _ = write_robot(spec.robot["kind"], Path(workdir) / f"robot_{key}", force=True, **params)  # same key, same robot
    return Biped.from_urdf(path, slope=slope)


def _controller_params(spec: SweepSpec, point: dict) -> dict:
    return {**spec.controller_fixed, **{k.split(".", 1)[1]: v for k, v in point.items() if k.startswith("controller.")}}


def _factory(spec: SweepSpec):
    if spec.controller == "passive":
        return lambda name, biped, params: None
    if spec.factory is None:
        raise PinbipedError(f"sweep controller '{spec.controller}' needs factory = 'module:function' (the pinbiped CLI sets one)")
    return resolve_factory(spec.factory)


def resolve_factory(path: str):
    """The batch controller factory ``path`` names, one of :data:`FACTORIES`: nothing else is imported."""
    if path not in FACTORIES:
        raise PinbipedError(
            f"factory '{path}' is not allowed; choose one of {list(FACTORIES)} "
            "(other controllers register under the entry-point group 'pinbiped.controllers' and are named by controller.name)"
        )
    mod, _, fn = path.partition(":")
    try:
        return getattr(importlib.import_module(mod), fn)
    except (ImportError, AttributeError) as exc:
        raise PinbipedError(f"controller factory '{path}' cannot be imported ({exc})") from None


def _reason(exc: BaseException) -> str:
    return str(exc) if isinstance(exc, PinbipedError) else f"{type(exc).__name__}: {exc}"


def _text(status) -> str:
    return status.value if isinstance(status, enum.Enum) else str(status)


def _initial_states(spec: SweepSpec, biped, ctrl, members):
    from .controller import start_state

    X0, contact = [], []
    for i, (_, pt) in enumerate(members):
        c, x = start_state(biped, ctrl, i)
        for k, v in pt.items():
            if k.startswith("x0."):
                x[_index(k, x)] = v
        for k, (src, scale) in spec.tie.items():
            x[_index(k, x)] = scale * pt[src]
        if not np.all(np.isfinite(x)):
            raise PinbipedError(f"initial state {x.tolist()} is not finite")
        X0.append(x)
        contact.append(c)
    return np.array(X0), np.array(contact)


def _index(name: str, x) -> int:
    k = int(name.split(".", 1)[1])
    if k >= len(x):
        raise PinbipedError(f"'{name}': the state has {len(x)} entries (x0.0 .. x0.{len(x) - 1})")
    return k


def _walk_group(spec, factory, biped, members, params) -> list:
    """Batched walks of one robot model; the trajectories, in ``members``' order."""
    from .options import SimOptions
    from .simulate import simulate_batch

    ctrl = factory(spec.controller, biped, params)
    X0, contact = _initial_states(spec, biped, ctrl, members)
    return simulate_batch(
        biped, ctrl, X0, contacts=contact, steps=spec.steps, options=SimOptions(rtol=spec.rtol, atol=spec.rtol, record=False)
    )


def _evaluate_group(spec, factory, biped, members, chunk_id, rows) -> None:
    from .metrics import step_metrics
    from .options import SimOptions
    from .poincare import find_fixed_point

    params = [_controller_params(spec, pt) for _, pt in members]
    try:
        trs = _walk_group(spec, factory, biped, members, params)
    except Exception as exc:  # noqa: BLE001 - a bad point must not fail the others: walk them one by one
        if len(members) == 1:
            idx, pt = members[0]
            rows[idx] = _row(idx, chunk_id, pt, "error", _reason(exc))
            return
        for one in range(len(members)):
            _evaluate_group(spec, factory, biped, members[one : one + 1], chunk_id, rows)
        return
    for i, ((idx, pt), tr) in enumerate(zip(members, trs)):
        status = _text(tr.status)
        row = _row(idx, chunk_id, pt, status, tr.reason)
        row["walked"] = walked(tr, spec.steps)
        row["steps_done"] = tr.n_steps
        if tr.n_steps:
            s = tr.steps_summary()[-1]
            row.update(period=s["period"], step_length=s["step_length"], speed=s["step_length"] / s["period"])
        if spec.analyze and row["walked"]:
            try:
                one = factory(spec.controller, biped, [params[i]])
                fp = find_fixed_point(
                    biped,
                    one,
                    tr.events[-1].x_post,
                    contact=tr.events[-1].contact_post,
                    options=SimOptions(rtol=1e-10, atol=1e-10, record=False),
                )
                sm = step_metrics(biped, fp.trajectory)[-1]
                row.update(
                    stable=bool(fp.stable),
                    max_abs_multiplier=float(np.abs(fp.multipliers).max()),
                    period=sm.period,
                    step_length=sm.step_length,
                    speed=sm.speed,
                    specific_resistance=sm.specific_resistance,
                )
            except Exception as exc:  # noqa: BLE001 - recorded with the point
                row.update(stable=False, reason=f"fixed point: {_reason(exc)}")
        rows[idx] = row


def evaluate_chunk(spec: SweepSpec, chunk_id: int, points: list[tuple[int, dict]]) -> list[dict]:
    """Evaluate one chunk: batched walks (one ``simulate_batch`` per robot variant and slope),
    then fixed points where asked. Never raises for a bad point: its row (and only its row) says why."""
    factory = _factory(spec)
    rows: dict = {}
    with tempfile.TemporaryDirectory() as work:
        groups: dict = {}
        for idx, pt in points:  # one robot model per (robot parameters, slope) in the chunk
            params = _robot_params(spec, pt)
            key = (json.dumps(params, sort_keys=True), pt.get("slope"))
            groups.setdefault(key, (params, pt.get("slope"), []))[2].append((idx, pt))
        for params_robot, slope, members in groups.values():
            try:
                biped = _robot(spec, params_robot, slope, work)
            except Exception as exc:  # noqa: BLE001 - recorded with the points of that robot
                for idx, pt in members:
                    rows[idx] = _row(idx, chunk_id, pt, "error", _reason(exc))
                continue
            _evaluate_group(spec, factory, biped, members, chunk_id, rows)
    return [rows[idx] for idx, _ in points]


def _row(idx, chunk_id, pt, status, reason) -> dict:
    row = {c: None for c in COLUMNS}
    row.update(point=idx, chunk=chunk_id, status=status, reason=reason, walked=False, steps_done=0)
    row.update({f"p:{k}": v for k, v in pt.items()})
    return row


def check_spec(spec: SweepSpec) -> None:
    """Refuse, before any work, a spec whose robot, controller or state entries cannot be built:
    the first point's robot and controller are made and its initial state set."""
    factory = _factory(spec)
    _, first = next(spec.chunks())
    idx, pt = first[0]
    params = [_controller_params(spec, pt)]
    with tempfile.TemporaryDirectory() as work:
        biped = _robot(spec, _robot_params(spec, pt), pt.get("slope"), work)
        ctrl = factory(spec.controller, biped, params)
        _initial_states(spec, biped, ctrl, [(idx, pt)])


# ---------------------------------------------------------------------- running
@validate.checked(
    spec=validate.instance(SweepSpec, "a SweepSpec (pinbiped.sweep.load_sweep(file) or parse_sweep(dict))"),
    out=validate.path,
    scheduler=validate.optional(validate.text),
    resume=validate.flag,
    progress=validate.flag,
)
def run_sweep(
    spec: SweepSpec,
    out,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    progress: bool = True,
) -> Path:
    """Run every chunk not yet finished; ``scheduler``: None (local processes, all cores),
    'local-dask' (a Dask LocalCluster) or 'tcp://HOST:PORT' (a Dask cluster). Nothing is written
    before the spec and the scheduler are accepted; the folder is locked while it is written."""
    from tqdm import tqdm

    out = Path(out)
    if scheduler is not None:
        check_scheduler(scheduler)
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and 1 <= workers <= MAX_WORKERS):
        raise PinbipedError(f"workers must be a whole number in 1..{MAX_WORKERS}, got {workers!r}")
    if out.exists() and not out.is_dir():
        raise PinbipedError(f"--out {out} is a file; give a folder for the results")
    check_spec(spec)
    if out.exists() and any(p.name not in OWN_FILES for p in out.iterdir()):  # only this layout's own files: nothing to lose
        if not resume:
            raise PinbipedError(f"{out} already holds results; use --resume to continue it or choose another folder")
        old = read_meta(out)
        if old["digest"] != spec.digest():
            raise PinbipedError(f"{out} holds a different sweep (spec digest {old['digest']} != {spec.digest()})")
    with contextlib.ExitStack() as stack:
        client = None if scheduler is None else stack.enter_context(_dask_client(scheduler, workers))  # reached before writing
        out.mkdir(parents=True, exist_ok=True)
        stack.enter_context(FolderLock(out))
        remove_stale_temporaries(out)  # a killed run's half-written parts
        legacy = not (out / "_sweep.json").exists()
        write_meta(out, spec)
        done = _valid_parts(out, spec, upgrade=legacy)
        todo = (c for c in spec.chunks() if c[0] not in done)
        n_points = spec.n_points - sum(spec.chunk_size(i) for i in done)
        bar = tqdm(total=n_points, unit="pt", disable=not progress, desc=spec.name)
        stack.callback(bar.close)
        try:
            if client is None:
                _run_local(spec, out, todo, workers, bar, spec.n_chunks - len(done))
            else:
                _run_dask(spec, out, todo, client, workers, bar)
        except BaseException:  # cut short (Ctrl-C, a failure): the bar is cleared, not left as a line above the message
            bar.leave = False
            raise
    return out


def _valid_parts(out: Path, spec: SweepSpec, upgrade: bool) -> set[int]:
    """The chunks whose parts are finished parts of ``spec``; the others are removed (redone).
    ``upgrade``: rewrite valid parts of a 0.1.0 folder with the sweep's schema."""
    done = set()
    for cid in part_ids(out):
        path = part_path(out, cid)
        if cid >= spec.n_chunks or part_problem(path, spec, cid) is not None:
            path.unlink(missing_ok=True)
            continue
        if upgrade:
            import pyarrow.parquet as pq

            write_part(out, spec, cid, pq.read_table(path).to_pylist())
        done.add(cid)
    return done


def _run_local(spec, out, todo, workers, bar, n_todo: int):
    def done(i, args, part):
        write_part(out, spec, i, part)
        bar.update(len(args[2]))

    run_local(evaluate_chunk, ((i, (spec, i, c)) for i, c in todo), workers, done, n_todo)


def _run_dask(spec, out, todo, client, workers, bar):
    def done(i, args, part):
        write_part(out, spec, i, part)
        bar.update(len(args[2]))

    run_dask(client, evaluate_chunk, ((i, (spec, i, c)) for i, c in todo), workers, done)


# ---------------------------------------------------------------------- reading results
def _table(value, name, arguments=None):
    """Rule: a result table of ``load_results`` (a pyarrow Table with the outcome columns)."""
    import pyarrow as pa

    if not isinstance(value, pa.Table) or not {"walked", "stable"} <= set(value.column_names):
        raise PinbipedError(f"{name} must be a sweep's result table (pinbiped.sweep.load_results(folder)), got {type(value).__name__}")
    return value


@validate.checked(table=_table)
def summary(table) -> dict:
    """Counts of the outcomes of a result table (``load_results``)."""
    n = table.num_rows
    walked = sum(1 for v in table.column("walked").to_pylist() if v)
    stable = sum(1 for v in table.column("stable").to_pylist() if v)
    return {"points": n, "walked": walked, "stable": stable, "failed": n - walked, "fraction_walked": walked / n if n else None}


@validate.checked(
    out=validate.path,
    png=validate.optional(validate.path),
    x=validate.optional(validate.text),
    y=validate.optional(validate.text),
    contour=validate.text,
)
def plot_results(out, png=None, x: str | None = None, y: str | None = None, contour: str = "period") -> Path:
    """Map over one or two swept axes: fell / walked / stable (where analysed), contours of ``contour``
    (grids; random samples are drawn as points)."""
    out = Path(out)
    table = load_results(out)
    meta = read_meta(out)
    if table.num_rows == 0:
        raise PinbipedError(f"{out} holds no finished points yet; run (or --resume) the sweep first")
    if contour not in NUMERIC:
        raise PinbipedError(f"--contour must be a numeric column, one of {list(NUMERIC)}; got '{contour}'")
    cols = {k[2:]: np.asarray(table.column(k).to_pylist(), dtype=float) for k in table.column_names if k.startswith("p:")}
    for k, v in cols.items():
        if not np.all(np.isfinite(v)):
            raise PinbipedError(f"axis '{k}' holds non-finite values; cannot place those points on a map")
    varying = [k for k in sorted(cols) if len(np.unique(cols[k])) > 1]
    if not varying:
        raise PinbipedError("the sweep has no varying axis to plot")
    for flag, name in (("--x", x), ("--y", y)):
        if name is not None and name not in cols:
            raise PinbipedError(f"{flag} '{name}' is not a swept axis; choose one of {sorted(cols)}")
    x = x or varying[0]
    y = y or next((k for k in varying if k != x), None)
    png = Path(png) if png else out / "_sweep.png"
    if not png.parent.is_dir():
        raise PinbipedError(f"--png {png}: folder {png.parent} does not exist")
    walked = np.array([bool(v) for v in table.column("walked").to_pylist()])
    state = np.where([bool(v) for v in table.column("stable").to_pylist()], 2.0, walked.astype(float))
    level = np.array([np.nan if v is None else v for v in table.column(contour).to_pylist()], dtype=float)
    level[~walked] = np.nan
    from .viz.plots import figure, save

    fig = figure(figsize=(6, 5))
    ax = fig.subplots()
    xv, yv = cols[x], (cols[y] if y else np.zeros_like(cols[x]))
    if meta["spec"].get("sample") == "random":
        mesh = ax.scatter(xv, yv, c=state, s=12, cmap="RdYlGn", vmin=0, vmax=2)
    else:
        xs, ys = np.unique(xv), np.unique(yv)
        grid = np.full((len(ys), len(xs)), np.nan)
        lev = np.full_like(grid, np.nan)
        i, j = np.searchsorted(ys, yv), np.searchsorted(xs, xv)
        grid[i, j], lev[i, j] = state, level
        mesh = ax.pcolormesh(xs, ys, grid, shading="nearest", cmap="RdYlGn", vmin=0, vmax=2)
        if y and np.isfinite(lev).sum() >= 4 and len(xs) > 1 and len(ys) > 1 and np.nanmax(lev) > np.nanmin(lev):
            cs = ax.contour(xs, ys, lev, colors="k", linewidths=0.7)
            ax.clabel(cs, fontsize=7)
    cbar = fig.colorbar(mesh, ax=ax, ticks=[0, 1, 2])
    cbar.ax.set_yticklabels(["fell", "walked", "stable"])
    ax.set_xlabel(x)
    ax.set_ylabel(y or "")
    ax.set_title(f"{meta['spec'].get('name', 'sweep')} (contours: {contour})")
    return save(fig, png)
