"""Result -> results folder: summary.json, trajectories.npz, events.csv,
figures and the diagram export.

Every file is written to a temporary name in the same folder and renamed
into place, so a reader never sees a half-written file. ``mark_started``
writes a summary with ``"complete": false`` before a run begins (and removes
the files an earlier run of this program left there); the final summary
replaces it only after every other file is in place.
"""

import csv
import io
import os
import platform
import re
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_el import network_laws
from drake_el.choices import choices_text
from drake_el.files import atomic_write_bytes, atomic_write_text, write_json
from drake_el.scenario_types import StopKind, TriggerMode, event_keys
from drake_el.simulate import LETTER_TRIGGER_LAW, PLANAR_ARM, Result

# Every file name this program writes into a results folder (write_run,
# write_diagram, reproduce.reproduce, compare.compare), and the subfolders
# that hold runs (reproduce's order<m>/, compare's variants/<key>/). The one
# list that mark_started cleans up; tests/test_cli_folders.py checks that
# every command writes nothing else. scenario.yaml is the run's complete
# scenario (drake_el.scenario.dump_scenario): `drake-el simulate` runs it again.
# packets.npz: every packet's fate, with a network section.
SCENARIO_FILE = "scenario.yaml"
RUN_FILES = ("summary.json", SCENARIO_FILE, "trajectories.npz", "events.csv", "packets.npz")
FIGURE_FILES = ("observer.png", "tracking.png", "triggers.png")
REPLAY_FILES = ("replay.html",)
DIAGRAM_FILES = ("diagram.dot", "diagram.svg")
REPORT_FILES = ("report.md", "compare.md", "compare.png")
PROGRAM_FILES = RUN_FILES + FIGURE_FILES + REPLAY_FILES + DIAGRAM_FILES + REPORT_FILES
RUN_SUBFOLDER = re.compile(r"order\d+|variants/[^/]+")  # relative to a results folder


def _remove_program_files(folder: Path, keep: tuple[str, ...] = ()) -> None:
    """Removes the files of PROGRAM_FILES (and temporary files of those
    names that a killed process left) from ``folder``; nothing else."""
    for name in PROGRAM_FILES:
        if name in keep:
            continue
        for path in (folder / name, *folder.glob(f".{name}.*.tmp")):
            if path.is_file() or path.is_symlink():
                path.unlink(missing_ok=True)


def _run_subfolders(outdir: Path) -> list[Path]:
    candidates = [*outdir.glob("order*"), *outdir.glob("variants/*")]
    return sorted(
        p
        for p in candidates
        if RUN_SUBFOLDER.fullmatch(p.relative_to(outdir).as_posix())
        and p.is_dir()
        and not p.is_symlink()
    )


def _remove_if_empty(folder: Path) -> None:
    if folder.is_dir() and not folder.is_symlink():
        try:
            folder.rmdir()  # refused when anything is left in it
        except OSError:
            pass


def remove_stale_files(outdir: Path) -> None:
    """Removes what an earlier run of this program left in ``outdir``: the
    files of PROGRAM_FILES at the top (but summary.json, which the caller
    has just replaced) and in the run subfolders, which are removed when
    that leaves them empty. Files of other names are never touched."""
    outdir = Path(outdir)
    _remove_program_files(outdir, keep=("summary.json",))
    for sub in _run_subfolders(outdir):
        _remove_program_files(sub)
        _remove_if_empty(sub)
    _remove_if_empty(outdir / "variants")


@dataclass(frozen=True)
class FolderLayout:
    """What a command writes into its results folder, checked before it
    writes anything there.

    Attributes:
        kind: the command (simulate, reproduce, compare, study): the kind of
            folder it writes (:func:`drake_el.folder_kinds.check_folder_kind`).
        files: the files at the top.
        subfolders: {relative folder: its files} (a batch's run folders).
        marker: the top file that says whether the command finished
            (summary.json; a study's study.json).
    """

    kind: str
    files: tuple[str, ...]
    subfolders: dict[str, tuple[str, ...]] = field(default_factory=dict)
    marker: str = "summary.json"

    def check(self, outdir: Path, key: str = "--output") -> None:
        """Refuses (ScenarioError naming ``key``) a folder this command
        cannot fill (:func:`drake_el.results.check_output_folder`)."""
        check_output_folder(Path(outdir), self.files, self.subfolders, key, kind=self.kind)


# What a single run's folder holds (simulate, and each run folder of
# reproduce, compare and study).
ONE_RUN = RUN_FILES + FIGURE_FILES + REPLAY_FILES + DIAGRAM_FILES


def check_output_folder(
    outdir: Path,
    files: tuple[str, ...],
    subfolders: dict[str, tuple[str, ...]] | None = None,
    key: str = "--output",
    kind: str | None = None,
) -> None:
    """Refuses (ScenarioError) a results folder a command cannot fill: a
    path on its way that exists but is not a folder or is a symbolic link
    to a missing target (mkdir would fail late with "File exists"), a
    file it writes (``files`` at the top, ``subfolders``: {relative folder:
    its files}) whose name a folder, a FIFO, a device or a socket holds,
    and, with ``kind`` (the command: simulate, reproduce, compare, study or
    diagram), a folder of another command's kind or inside a batch's
    folder (:func:`drake_el.folder_kinds.check_folder_kind`). Called
    before anything is written, so that a refused folder is left as it
    was. ``key`` names the argument in the message (the CLI's --output,
    the library's outdir). A symbolic link to a folder is followed; one
    with a file's name is removed when the run starts (mark_started), its
    target left alone."""
    from drake_el.files import not_regular
    from drake_el.scenario import ScenarioError

    outdir = Path(outdir)
    subs = subfolders or {}
    folders = [*reversed(outdir.parents), outdir]
    folders += [outdir / p for sub in subs for p in _parents(sub)]
    for folder in dict.fromkeys(folders):
        if folder.is_symlink() and not folder.exists():
            raise ScenarioError(f"{key}: {folder} is a symbolic link to a missing target")
        if folder.exists() and not folder.is_dir():
            raise ScenarioError(f"{key}: {folder} exists and is not a folder")
    for folder, names in [(outdir, files)] + [(outdir / sub, n) for sub, n in subs.items()]:
        for name in names:
            if (folder / name).is_dir():
                raise ScenarioError(
                    f"{key}: {folder / name} is a folder; drake-el writes a file of that name"
                )
            what = not_regular(folder / name)
            # A link of a run's names is removed when the run starts
            # (mark_started), its target left alone; no other is replaced.
            if what not in (None, "a folder") and not (
                what == "a symbolic link" and name in PROGRAM_FILES
            ):
                raise ScenarioError(
                    f"{key}: {folder / name} is {what}; drake-el writes a file of that name"
                )
    if kind is not None:
        from drake_el.folder_kinds import check_folder_kind

        check_folder_kind(outdir, kind, key)


#: drake-el simulate's folder.
RUN_LAYOUT = FolderLayout("simulate", ONE_RUN)


def _parents(sub: str) -> list[str]:
    """'variants/letter' -> ['variants', 'variants/letter']."""
    parts = sub.split("/")
    return ["/".join(parts[: k + 1]) for k in range(len(parts))]


def mark_started(outdir: Path, what: str, reason: str | None = None) -> None:
    """A placeholder summary: the folder is incomplete until replaced. Then
    the files an earlier run left in the folder are removed, so that a
    finished run's folder holds only its own files. The placeholder comes
    first: a folder being cleaned already says it is incomplete. Its reason
    is "``what`` started and has not finished" unless ``reason`` is given."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if (outdir / "summary.json").is_symlink():  # the link goes, its target stays
        (outdir / "summary.json").unlink()
    write_json(
        outdir / "summary.json",
        {"complete": False, "reason": reason or f"{what} started and has not finished"},
    )
    remove_stale_files(outdir)


RUN_QUEUED = "run queued; not started"
RUN_STARTED = "run started and has not finished"


def machine_description() -> str:
    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


# ----------------------------------------------------------------- metrics


CONSENSUS_TOLERANCE = 0.05  # rad: summary.json's time_to_consensus


def consensus_error(result: Result) -> np.ndarray:
    """max over followers and joints of |q_i - q_0|, per logged sample."""
    if not result.t.size:
        return np.zeros(0)
    return np.abs(result.q - result.q_leader[:, None, :]).max(axis=(1, 2))


def network_section(result: Result) -> dict | None:
    """summary.json's ``network``: transmissions, packets, held ages (None
    without a network)."""
    if result.packets is None:
        return None
    from drake_el import network_laws as nl
    from drake_el.scenario import scheduled_graphs

    graphs = scheduled_graphs(result.scenario.graph)
    links = nl.links([(a, b) for _, a, b in graphs])
    return nl.network_metrics(result.packets, links, result.t, result.num_followers)


def metrics(result: Result) -> dict:
    """The per-follower numbers of summary.json."""
    N = result.num_followers
    events = [len(e) for e in result.events]
    mins, medians = [], []
    for i in range(N):
        iet = result.inter_event_times(i)
        mins.append(float(iet.min()) if iet.size else None)
        medians.append(float(np.median(iet)) if iet.size else None)
    if result.t.size:
        ep = np.abs(result.q[-1] - result.q_leader[-1][None, :]).max(axis=1)
        ev = np.abs(result.v[-1] - result.v_leader[-1][None, :]).max(axis=1)
        half = result.t >= 0.5 * result.t[-1]
        err = result.tau[half] - result.tau_hat[half]
        rms_obs = np.sqrt(np.mean(err**2, axis=(0, 2)))
        pos = result.q - result.q_leader[:, None, :]
        rms_track = np.sqrt(np.mean(pos**2, axis=(0, 2)))
    else:
        ep = ev = rms_obs = rms_track = np.full(N, np.nan)
    t_span = result.t_reached
    samples = t_span / 1e-3 if t_span > 0 else float("nan")
    if result.scenario.trigger.mode is TriggerMode.CONTINUOUS or t_span < 1e-3:
        # No sampling at all, or not one 1 kHz sample to compare with.
        saved = [None] * N
    else:
        saved = [1.0 - e / samples if samples == samples and samples > 0 else None for e in events]
    return {
        "events_per_follower": events,
        "min_inter_event_time": mins,
        "median_inter_event_time": medians,
        "fraction_of_1khz_samples_saved": saved,
        "final_position_error": ep.tolist(),
        "final_velocity_error": ev.tolist(),
        "rms_position_error": rms_track.tolist(),
        "rms_observer_error": rms_obs.tolist(),
        "consensus_tolerance": CONSENSUS_TOLERANCE,
        "time_to_consensus": network_laws.consensus_time(
            result.t, consensus_error(result), CONSENSUS_TOLERANCE
        ),
    }


def robot_files_section(scenario) -> list | None:
    """Per follower, the model files of its nominal and actual robots with
    their SHA-256 hashes (:func:`drake_el.robot_files.robot_description`);
    None when every arm is a planar arm of rods (or a user's factory).

    Args:
        scenario: The run's scenario.

    Returns:
        ``[{"follower": i, "nominal": {...}, "actual": {...}}, ...]`` or None.
    """
    from drake_el.robot_files import robot_description

    if not any(arm.robot is not None for f in scenario.followers for arm in (f.nominal, f.actual)):
        return None
    return [
        {
            "follower": i,
            **{
                which: None
                if getattr(f, which).robot is None
                else robot_description(getattr(f, which).robot)
                for which in ("nominal", "actual")
            },
        }
        for i, f in enumerate(scenario.followers, start=1)
    ]


def stop_kind(value) -> StopKind:
    """summary.json's ``stop_kind`` (absent in the oldest summaries:
    finished) as a StopKind."""
    try:
        return StopKind(StopKind.FINISHED if value is None else value)
    except ValueError:
        raise ValueError(
            f"stop_kind: {value!r} is not one of {', '.join(k.value for k in StopKind)}"
        ) from None


def run_scenario(result: Result, t_requested: float | None = None):
    """The scenario a run ran: ``result.scenario`` with its ``t_final`` the
    end the run was asked to reach (``t_requested``, e.g. a ``--t-final``
    override; None: the scenario's own), whether it reached it or not."""
    s = result.scenario
    if t_requested is None or t_requested == s.t_final:
        return s
    from drake_el.scenario import with_end

    return with_end(s, float(t_requested))


def summary(result: Result, checks: dict | None, scenario=None) -> dict:
    """summary.json's content; its ``scenario`` is ``scenario`` (default:
    the Result's) as :func:`drake_el.scenario.scenario_document`."""
    s = result.scenario
    from drake_el.scenario import scenario_document

    return {
        "complete": result.complete,
        "reason": result.reason,
        "stop_kind": result.stop_kind.value,
        "t_final": result.t_reached,  # the end of the run (the requested end if complete)
        "t_requested": None,  # the end asked for: the CLI and reproduce fill it in
        "t_reached": result.t_reached,
        "num_followers": result.num_followers,
        **metrics(result),
        "wall_time_s": result.wall_time_s,
        "trigger": {
            "mode": s.trigger.mode.value,
            "min_interval": event_keys(s.trigger).min_interval,
            "switching": s.controller.switching,
            "law": result.trigger_law,
            "note": "min_interval > 0 is time regularization, not in the letter"
            if event_keys(s.trigger).min_interval > 0
            else "no time regularization (the letter as written)",
        },
        "controller": {"law": result.control_law},  # controller.law, or run(control_law=)'s name
        "network": network_section(result),
        "robot": result.robot,
        "layout": getattr(result, "layout", "per_follower"),
        "robot_files": robot_files_section(s),
        "stats": result.stats,
        "checks": checks,
        "choices": choices_text(
            s,
            None if result.robot == PLANAR_ARM else result.robot,
            None if result.trigger_law == LETTER_TRIGGER_LAW else result.trigger_law,
        ),
        "machine": machine_description(),
        "scenario": scenario_document(s if scenario is None else scenario),
    }


# ------------------------------------------------------------------- files


def write_trajectories(path: Path, result: Result) -> None:
    buf = io.BytesIO()
    np.savez_compressed(
        buf,
        t=result.t,
        q=result.q,
        v=result.v,
        u=result.u,
        tau=result.tau,
        tau_hat=result.tau_hat,
        q_leader=result.q_leader,
        v_leader=result.v_leader,
        # eta (K, N): eta_i of the dynamic rule, in dynamic mode only;
        # trigger_state (K, N, S): a StatefulTriggerLaw's x, with one only.
        **({} if result.eta is None else {"eta": result.eta}),
        **({} if result.trigger_state is None else {"trigger_state": result.trigger_state}),
    )
    atomic_write_bytes(path, buf.getvalue())


def write_packets(path: Path, packets) -> None:
    """packets.npz: one entry per packet and link (network_laws.PacketLog)."""
    buf = io.BytesIO()
    np.savez_compressed(buf, **packets.arrays())
    atomic_write_bytes(path, buf.getvalue())


def read_packets(path: Path):
    """The PacketLog of a packets.npz (ScenarioError naming the file)."""
    import zipfile

    from drake_el.scenario import ScenarioError

    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k]) for k in network_laws.PACKET_ARRAYS}
    except KeyError as e:
        raise ScenarioError(f"{path}: has no array {e}") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise ScenarioError(f"{path}: not readable ({' '.join(str(e).split())})") from None
    sizes = {a.shape for a in arrays.values()}
    if len(sizes) != 1 or len(next(iter(sizes))) != 1:
        raise ScenarioError(f"{path}: its arrays are not one entry per packet ({sorted(sizes)})")
    return network_laws.PacketLog(**arrays)


def write_events(path: Path, result: Result) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["follower", "time"])
    for i, ev in enumerate(result.events):
        for t in ev:
            w.writerow([i + 1, repr(float(t))])
    atomic_write_text(path, buf.getvalue())


_GRAPHVIZ_ID = re.compile(r"(?<![A-Za-z0-9_])(clusters|cluster|s|_)(\d+)")


def stable_graphviz(diagram, max_depth: int = 1) -> str:
    """Drake's Graphviz text with its run-dependent system ids renumbered in
    order of appearance, so that the export is the same on every run."""
    text = diagram.GetGraphvizString(max_depth=max_depth)
    ids: dict[str, int] = {}

    def renumber(m):
        new = ids.setdefault(m.group(2), len(ids))
        return f"{m.group(1)}{new}"

    lines = _GRAPHVIZ_ID.sub(renumber, text).splitlines()
    # Edges come out in pointer order: sort each run of edge lines.
    out, run = [], []
    for line in lines + [""]:
        if " -> " in line:
            run.append(line)
            continue
        out += sorted(run)
        run = []
        out.append(line)
    return "\n".join(out[:-1]) + "\n"


def write_diagram(outdir: Path, diagram, max_depth: int = 1) -> list[str]:
    """diagram.dot, and diagram.svg when Graphviz's ``dot`` is installed."""
    dot = stable_graphviz(diagram, max_depth)
    atomic_write_text(Path(outdir) / "diagram.dot", dot)
    written = ["diagram.dot"]
    exe = shutil.which("dot")
    if exe:
        proc = subprocess.run([exe, "-Tsvg"], input=dot.encode(), capture_output=True, timeout=60)
        if proc.returncode == 0:
            atomic_write_bytes(Path(outdir) / "diagram.svg", proc.stdout)
            written.append("diagram.svg")
    return written


def write_run(
    outdir: Path,
    result: Result,
    checks: dict | None = None,
    *,
    figures: bool = True,
    replay: bool | None = None,
    arm_factory=None,
    diagram=None,
    extra: dict | None = None,
    trajectories: bool = True,
    events: bool = True,
) -> dict:
    """Writes every file of a single run; summary.json last. Returns the summary.

    scenario.yaml is always written: the complete scenario of the run
    (:func:`drake_el.scenario.dump_scenario`), its ``t_final`` the end the
    run was asked to reach (``extra["t_requested"]`` when given, else the
    scenario's own), so that ``drake-el simulate scenario.yaml`` runs it
    again.

    Args:
        outdir: the results folder (created if missing).
        result: the run.
        checks: the theory report for summary.json (None: none).
        figures: whether to write the PNG figures.
        replay: whether to write replay.html (drake_el.replay.write_replay);
            None: when ``figures`` is true and the run's robot can be drawn
            (every robot but a user's arm_factory not given here).
        arm_factory: the factory that built the run's robot (None for the
            planar arm of rods and model files); only the replay needs it.
        diagram: a Diagram to export as diagram.dot (and .svg), or None.
        extra: more keys for summary.json.
        trajectories: whether to write trajectories.npz.
        events: whether to write events.csv (and, with a network,
            packets.npz).

    Returns:
        The summary written.
    """
    from drake_el.scenario import dump_scenario

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    t_requested = (extra or {}).get("t_requested")
    scenario = run_scenario(result, t_requested if isinstance(t_requested, (int, float)) else None)
    dump_scenario(scenario, outdir / SCENARIO_FILE)
    files = [SCENARIO_FILE]
    if trajectories:
        write_trajectories(outdir / "trajectories.npz", result)
        files.append("trajectories.npz")
    if events:
        write_events(outdir / "events.csv", result)
        files.append("events.csv")
    if events and result.packets is not None:  # with a network: every packet's fate
        write_packets(outdir / "packets.npz", result.packets)
        files.append("packets.npz")
    if figures:
        from drake_el import plots

        for name, fig in (
            ("observer.png", plots.observer_figure({result.scenario.observer.order: result})),
            ("tracking.png", plots.tracking_figure(result)),
            ("triggers.png", plots.triggers_figure(result)),
        ):
            plots.save_figure(fig, outdir / name)
            files.append(name)
    from drake_el.replay import drawable

    if replay is None:
        replay = figures and drawable(result, arm_factory)
    replay_notes = None
    if replay:
        from drake_el.replay import write_replay

        replay_notes = []
        write_replay(result, outdir / "replay.html", arm_factory=arm_factory, notes=replay_notes)
        files.append("replay.html")
    if diagram is not None:
        files += write_diagram(outdir, diagram)
    data = summary(result, checks, scenario)
    data["files"] = files
    if replay_notes is not None:
        data["replay"] = replay_notes
    if extra:
        data.update(extra)
    write_json(outdir / "summary.json", data)
    return data


# ----------------------------------------------------------------- reading

TRAJECTORY_ARRAYS = ("t", "q", "v", "u", "tau", "tau_hat", "q_leader", "v_leader")


def read_run(folder: Path) -> Result:
    """The Result of a run folder that :func:`write_run` wrote, rebuilt from
    its scenario.yaml (the scenario; in a folder written before it was,
    summary.json's ``scenario``), summary.json (how the run ended, its
    robot) and trajectories.npz (the logged arrays); events are left empty (events.csv
    is not read). Raises ScenarioError, in one line naming the file, for a
    folder that is missing, incomplete or corrupt.

    Args:
        folder: the run folder.

    Returns:
        The run's Result.
    """
    import json
    import zipfile

    from drake_el.scenario import ScenarioError, load_scenario

    if not isinstance(folder, (str, os.PathLike)) or str(folder) == "":
        raise ScenarioError(f"folder: expected a run folder's path, got {folder!r}")
    folder = Path(folder)
    if not folder.is_dir():
        raise ScenarioError(f"{folder}: no such run folder")
    summary_path = folder / "summary.json"
    if not summary_path.is_file():
        raise ScenarioError(f"{summary_path}: missing (not a run folder of drake-el)")
    try:
        data = json.loads(summary_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ScenarioError(
            f"{summary_path}: not readable JSON ({' '.join(str(e).split())})"
        ) from None
    scenario_path = folder / SCENARIO_FILE
    finished = isinstance(data, dict) and (
        "files" in data or isinstance(data.get("scenario"), dict)
    )
    if not finished:
        reason = data.get("reason") if isinstance(data, dict) else None
        why = f" ({reason})" if isinstance(reason, str) else ""
        raise ScenarioError(f"{summary_path}: holds no scenario: not a finished run{why}")
    if scenario_path.is_file():
        scenario = load_scenario(scenario_path, older=True)
    elif isinstance(data.get("scenario"), dict):
        # A folder written before scenario.yaml was: summary.json's scenario,
        # where an arm with a model file also held the unused masses and lengths.
        document = data["scenario"]
        for follower in document.get("followers") or []:
            for which in ("nominal", "actual"):
                arm = follower.get(which) if isinstance(follower, dict) else None
                if isinstance(arm, dict) and arm.get("robot") is not None:
                    arm.pop("masses", None)
                    arm.pop("lengths", None)
        try:
            scenario = load_scenario(data=json.dumps(document), older=True)
        except ScenarioError as e:
            raise ScenarioError(f"{summary_path}: its scenario: {e}") from None
    else:
        raise ScenarioError(f"{scenario_path}: missing")
    npz_path = folder / "trajectories.npz"
    if not npz_path.is_file():
        raise ScenarioError(f"{npz_path}: missing")
    try:
        with np.load(npz_path, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k], dtype=float) for k in TRAJECTORY_ARRAYS}
            eta = np.asarray(npz["eta"], dtype=float) if "eta" in npz.files else None
            trigger_state = (
                np.asarray(npz["trigger_state"], dtype=float)
                if "trigger_state" in npz.files
                else None
            )
    except KeyError as e:
        raise ScenarioError(f"{npz_path}: has no array {e}") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise ScenarioError(f"{npz_path}: not readable ({' '.join(str(e).split())})") from None
    K, N, n = arrays["t"].size, scenario.num_followers, scenario.num_joints
    expected = {"t": (K,), "q_leader": (K, n), "v_leader": (K, n)}
    for key in TRAJECTORY_ARRAYS:
        shape = expected.get(key, (K, N, n))
        if arrays[key].shape != shape:
            raise ScenarioError(
                f"{npz_path}: {key} has shape {arrays[key].shape}, expected {shape} "
                f"({K} samples, {N} followers, {n} joints)"
            )
    if eta is not None and eta.shape != (K, N):
        raise ScenarioError(f"{npz_path}: eta has shape {eta.shape}, expected {(K, N)}")
    if trigger_state is not None and (trigger_state.ndim != 3 or trigger_state.shape[:2] != (K, N)):
        raise ScenarioError(
            f"{npz_path}: trigger_state has shape {trigger_state.shape}, expected {(K, N)} + (size,)"
        )
    packets = None
    if scenario.network is not None and (folder / "packets.npz").is_file():
        packets = read_packets(folder / "packets.npz")
    robot = data.get("robot", PLANAR_ARM)
    law = data.get("trigger", {}).get("law") if isinstance(data.get("trigger"), dict) else None
    controller = data.get("controller") if isinstance(data.get("controller"), dict) else {}
    control_law = controller.get("law", scenario.controller.law)
    layout = data.get("layout", "per_follower")
    return Result(
        scenario=scenario,
        events=[np.zeros(0) for _ in range(N)],
        complete=bool(data.get("complete", False)),
        reason=str(data.get("reason", "")),
        stop_kind=stop_kind(data.get("stop_kind")),
        t_reached=float(data.get("t_reached") or (arrays["t"][-1] if K else 0.0)),
        wall_time_s=float(data.get("wall_time_s") or 0.0),
        robot=robot if isinstance(robot, str) else str(robot),
        trigger_law=law if isinstance(law, str) else LETTER_TRIGGER_LAW,
        control_law=control_law if isinstance(control_law, str) else scenario.controller.law,
        layout=layout if isinstance(layout, str) else "per_follower",
        eta=eta,
        trigger_state=trigger_state,
        packets=packets,
        **arrays,
    )
