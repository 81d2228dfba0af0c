"""``persimon run``: one agent process per robot, plus the monitor in this process."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from persimon._io import write_json
from persimon.errors import InputError, RuntimeFault
from persimon.runtime._messages import StartMessage
from persimon.runtime._monitor import Monitor
from persimon.runtime._setup import (
    DEFAULT_TRACKING_MARGIN,
    check_starts,
    free_base_port,
    runtime_zones,
)
from persimon.runtime._transport import Faults, Transport

__all__ = ["RunResult", "Runner", "run"]


@dataclass(frozen=True)
class RunResult:
    """Outcome of a run: the monitor's summary record and each agent's own summary."""

    log: Path | None
    summary: dict[str, Any]
    agents: dict[str, dict[str, Any] | None]
    exit_codes: dict[str, int | None]
    events: list[dict[str, Any]] = field(default_factory=list)

    @property
    def collisions(self) -> list[str]:
        """Robot pairs that came closer than their clearance (monitor's poses)."""
        return list(self.summary["collisions"])

    @property
    def breaches(self) -> list[str]:
        """Every figure beyond its bound (loss per lap, tracking error, separation, exits)."""
        return list(self.summary.get("breaches", []))


class Runner:
    """Starts and supervises the agent processes of one run, and runs the monitor.

    Parameters
    ----------
    scenario, solution : path
        Scenario and solution files, passed to every agent.
    duration : float
        Simulated seconds.
    speedup : float
        Simulated seconds per wall second.
    log : path, optional
        JSON-lines log to write.
    faults : Faults or mapping of robot name to Faults, optional
        Fault injection per agent.
    base_port : int, optional
        First loopback port (default: a free range).
    startup : float
        Wall seconds between the moment every agent is up and simulated time 0.
    startup_timeout : float
        Longest wait (wall s) for the agents to come up.
    tracking_margin : float
        Inflation of the zones for the tracking error (m).
    agent_args : sequence of str
        Extra options for every ``persimon agent``.
    robot_args : mapping of robot name to sequence of str, optional
        Extra options for one robot's agent (e.g. a ``--stop-at`` disturbance).
    workdir : path, optional
        Directory for the zone table and the agents' outputs (kept); default: a temporary
        directory removed by :meth:`close`.
    """

    def __init__(self, scenario: str | os.PathLike[str], solution: str | os.PathLike[str],
                 duration: float, *, speedup: float = 1.0,
                 log: str | os.PathLike[str] | None = None,
                 faults: Faults | Mapping[str, Faults] | None = None,
                 base_port: int | None = None, startup: float = 0.5,
                 startup_timeout: float = 60.0, tracking_margin: float = DEFAULT_TRACKING_MARGIN,
                 agent_args: Sequence[str] = (),
                 robot_args: Mapping[str, Sequence[str]] | None = None,
                 workdir: str | os.PathLike[str] | None = None) -> None:
        from persimon.avoidance import zones_to_json
        from persimon.controllers import load_solution, with_solution_starts
        from persimon.scenario import load_scenario

        if not (duration > 0 and speedup > 0):
            msg = f"duration and speedup must be > 0 (got {duration} s, x{speedup})"
            raise InputError(msg)
        self.scenario_path, self.solution_path = str(scenario), str(solution)
        self.scenario = load_scenario(self.scenario_path)
        # Fail here, not in every agent.
        self.solution = load_solution(self.solution_path, self.scenario)
        # A synchronised plan's phases are part of it: its starts, as every agent uses.
        self.scenario = with_solution_starts(self.scenario, self.solution)
        self.names = [r.name for r in self.scenario.robots]
        self.duration, self.speedup = float(duration), float(speedup)
        self.zones = runtime_zones(self.scenario, tracking_margin)
        from persimon.runtime._setup import robot_motion

        check_starts(self.scenario, self.zones,
                     {r.name: robot_motion(self.scenario, self.solution, i)
                      for i, r in enumerate(self.scenario.robots)})
        self.session = f"run-{uuid.uuid4().hex[:8]}"
        n = len(self.names)
        self.base_port = free_base_port(n + 2) if base_port is None else int(base_port)
        if not 1 <= self.base_port <= 65536 - (n + 2):
            msg = (f"--base-port must leave room for {n + 2} consecutive ports below 65536 "
                   f"(1..{65536 - (n + 2)}; got {self.base_port})")
            raise InputError(msg)
        self.faults = faults
        self.startup = float(startup)
        self.startup_timeout = float(startup_timeout)
        self.agent_args = list(agent_args)
        self.robot_args = {str(k): list(v) for k, v in (robot_args or {}).items()}
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if workdir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix="persimon-run-")
            workdir = self._tmp.name
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.zones_file = self.workdir / "zones.json"
        write_json(self.zones_file, zones_to_json(self.zones))
        self.log_path = None if log is None else Path(log)
        self._log: IO[str] | None = None
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._outputs: dict[str, list[Path]] = {nm: [] for nm in self.names}
        self.exit_codes: dict[str, int | None] = dict.fromkeys(self.names)
        self.monitor: Monitor | None = None
        self.transport: Transport | None = None
        self.epoch: float | None = None

    # ------------------------------------------------------------------ processes

    def _faults_for(self, name: str) -> Faults:
        if isinstance(self.faults, Faults):
            return self.faults
        return (self.faults or {}).get(name, Faults())

    def command(self, name: str) -> list[str]:
        """The ``persimon agent`` command line of robot ``name``."""
        f = self._faults_for(name)
        cmd = [sys.executable, "-m", "persimon", "agent", self.scenario_path,
               "--solution", self.solution_path, "--robot", name,
               "--zones", str(self.zones_file), "--session", self.session,
               "--speedup", repr(self.speedup), "--duration", repr(self.duration),
               "--base-port", str(self.base_port), "--exit-with-parent"]
        # The first agents wait for the start message; a restarted one joins the running clock.
        cmd += ["--wait-start"] if self.epoch is None else ["--epoch", repr(self.epoch)]
        if f.active:
            cmd += ["--drop", repr(f.drop), "--duplicate", repr(f.duplicate),
                    "--delay", repr(f.delay), "--seed", str(f.seed)]
        return cmd + self.agent_args + self.robot_args.get(name, [])

    def spawn(self, name: str) -> None:
        """Start (or restart) the agent of robot ``name`` in its own process group.

        A restarted agent re-localises: it is given the robot's last reported position and
        arc length (``--pose``) and starts at rest there, not at the scenario's start.
        """
        if name in self.procs and self.procs[name].poll() is None:
            msg = f"agent {name!r} is already running (pid {self.procs[name].pid})"
            raise RuntimeFault(msg)
        k = len(self._outputs[name])
        extra: list[str] = []
        if k > 0 and self.monitor is not None:
            self.monitor.poll()
            tr = self.monitor.tracks[self.monitor.index[name]]
            if tr.t:
                extra = ["--pose", f"{tr.x[-1]!r},{tr.y[-1]!r},{tr.s[-1]!r}"]
        out = self.workdir / f"{name}.{k}.out"
        err = self.workdir / f"{name}.{k}.err"
        self._outputs[name].append(out)
        with out.open("wb") as fo, err.open("wb") as fe:
            self.procs[name] = subprocess.Popen(self.command(name) + extra, stdout=fo,
                                                stderr=fe,
                                                stdin=subprocess.DEVNULL,
                                                start_new_session=True)

    def kill(self, name: str) -> None:
        """SIGKILL robot ``name``'s agent (its whole process group): a crash, no goodbye."""
        p = self.procs.get(name)
        if p is not None and p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)
        if p is not None:
            self.exit_codes[name] = p.returncode

    def start(self) -> Runner:
        """Open the monitor's session and the log, spawn every agent, start the clock.

        Simulated time 0 is set only once every agent is up (its liveliness token seen), so
        slow process start-up never shifts one robot against the others; the epoch then
        travels in a start message, repeated until every agent has reported a pose.
        """
        n = len(self.names)
        # The log first: an unwritable log is the user's error, found before any session or
        # process exists (an open Zenoh session left behind kept the command from exiting).
        if self.log_path is not None:
            try:
                self.log_path.parent.mkdir(parents=True, exist_ok=True)
                self._log = self.log_path.open("w", encoding="utf-8")
            except OSError as e:
                msg = (f"cannot write the log {self.log_path}: {e.strerror or e}; "
                       "choose a writable location")
                raise InputError(msg) from None
        self.transport = Transport(
            self.session, "monitor", [f"tcp/127.0.0.1:{self.base_port + n}"],
            [f"tcp/127.0.0.1:{self.base_port + i}" for i in range(n)], poses=True)
        from persimon.runtime._drift import synchronised_plans

        self.monitor = Monitor(self.scenario, self.zones, self.transport, log=self._log,
                               speedup=self.speedup, epoch=None, duration=self.duration,
                               header={"scenario": self.scenario_path,
                                       "solution": self.solution_path,
                                       "session": self.session, "base_port": self.base_port},
                               plans=synchronised_plans(self.scenario, self.solution,
                                                        self.duration),
                               lag=max(0.5, self._agent_option("--lookback", 1.0) + 0.3))
        for name in self.names:
            self.spawn(name)
        m = self.monitor
        deadline = time.time() + self.startup_timeout
        while not all(m.alive.values()):
            self._check_agents_running()
            if time.time() > deadline:
                missing = [k for k, v in m.alive.items() if not v]
                msg = (f"agents {missing} did not come up within {self.startup_timeout} s; "
                       f"their stderr: {self.stderr(missing[0])[-500:]!r}")
                raise RuntimeFault(msg)
            m.poll()
            time.sleep(0.02)
        self.epoch = time.time() + self.startup
        m.set_epoch(self.epoch)
        k = 0
        while not all(tr.t for tr in m.tracks) and time.time() < deadline:
            self._check_agents_running()
            k += 1
            self.transport.send(StartMessage(sender="monitor", inc=0, msg_id=f"start:{k}",
                                             ts=0, epoch=self.epoch), faulty=False)
            for _ in range(5):
                m.poll()
                time.sleep(0.02)
        return self

    def _check_agents_running(self) -> None:
        for name, p in self.procs.items():
            if p.poll() is not None:
                msg = (f"agent {name!r} exited with status {p.returncode} while starting; its "
                       f"stderr: {self.stderr(name)[-500:]!r}")
                raise RuntimeFault(msg)

    # ------------------------------------------------------------------ driving

    def sim_time(self) -> float:
        """Simulated time now (s); 0 before the start."""
        return 0.0 if self.epoch is None else (time.time() - self.epoch) * self.speedup

    def wait(self, t_sim: float | None = None, *, until: Callable[[Monitor], bool] | None = None,
             timeout: float = 60.0, on_tick: Callable[[Monitor], None] | None = None) -> bool:
        """Run the monitor until simulated ``t_sim``, ``until(monitor)`` is true, or all agents
        exited; returns whether ``until`` became true. ``timeout`` is in wall seconds."""
        assert self.monitor is not None
        deadline = time.time() + timeout
        while time.time() < deadline:
            self.monitor.poll()
            if on_tick is not None:
                on_tick(self.monitor)
            if until is not None and until(self.monitor):
                return True
            if t_sim is not None and self.sim_time() >= t_sim:
                return False
            if all(p.poll() is not None for p in self.procs.values()):
                return False
            time.sleep(0.02)
        if t_sim is None and until is not None:
            msg = f"run: condition not met within {timeout} wall s"
            raise RuntimeFault(msg)
        return False

    def finish(self, timeout: float = 30.0,
               on_tick: Callable[[Monitor], None] | None = None) -> RunResult:
        """Let the run reach its duration, collect agents and write the summary record."""
        assert self.monitor is not None
        assert self.epoch is not None
        end = self.duration / self.speedup + self.epoch
        self.wait(self.duration, timeout=max(0.0, end - time.time()) + timeout, on_tick=on_tick)
        deadline = time.time() + timeout
        while time.time() < deadline and any(p.poll() is None for p in self.procs.values()):
            self.monitor.poll()
            time.sleep(0.02)
        # Last pose batches are in flight when the agents exit.
        for _ in range(25):
            self.monitor.poll()
            time.sleep(0.02)
        for name in self.names:
            p = self.procs.get(name)
            if p is not None and p.poll() is None:
                self.kill(name)
            elif p is not None:
                self.exit_codes[name] = p.returncode
        self.monitor.advance(self.duration)
        summary = self.monitor.summary()
        agents = {n: self._agent_summary(n) for n in self.names}
        summary["agents"] = agents
        summary["exit_codes"] = dict(self.exit_codes)
        summary.update(self.report(summary, agents))
        self.monitor.write(summary)
        return RunResult(self.log_path, summary, agents, dict(self.exit_codes),
                         list(self.monitor.events))

    def lost_bounds(self, lag: float = 0.0) -> dict[str, float]:
        """Worst-case time lost per lap (s) of every robot: the run's zone table and the
        motions its agents drive, with braking and restart at the robots' limits.

        ``lag`` (simulated s): the largest lag of an agent's clock behind the wall clock when
        it asked for a zone (the agents' ``request_lag``), an allowance for the order of
        requests like the request lead."""
        from persimon.avoidance import braking_of, worst_case_waiting
        from persimon.runtime._setup import request_lead_times, robot_motion

        motions = {r.name: robot_motion(self.scenario, self.solution, i)
                   for i, r in enumerate(self.scenario.robots)}
        brk = braking_of(self.scenario)
        lead = self._agent_option("--request-lead", 0.0)
        # Agents ask two 0.01 s steps ahead of their braking point besides the lead.
        leads = request_lead_times(self.zones, motions, brk,
                                   lead * self.speedup + 0.02 + max(0.0, lag))
        return worst_case_waiting(self.zones, motions, braking=brk, request_leads=leads)

    def _agent_option(self, name: str, default: float) -> float:
        """A numeric option given to every agent (``agent_args``), else its default."""
        if name in self.agent_args[:-1]:
            return float(self.agent_args[self.agent_args.index(name) + 1])
        return default

    def report(self, summary: Mapping[str, Any],
               agents: Mapping[str, Mapping[str, Any] | None]) -> dict[str, Any]:
        """Per robot figures against their bounds, and the breaches (:mod:`._report`)."""
        from persimon.runtime._report import robot_report

        sc = self.scenario
        return robot_report(self.names, {r.name: float(r.start) for r in sc.robots},
                            {r.name: float(r.path.length) for r in sc.robots},
                            self.lost_bounds(max((float((a or {}).get("request_lag", 0.0))
                                                  for a in agents.values()), default=0.0)),
                            summary, agents, self.exit_codes,
                            losses_checked="--adaptive" not in self.agent_args)

    def _agent_summary(self, name: str) -> dict[str, Any] | None:
        outs = self._outputs[name]
        if not outs or not outs[-1].exists():
            return None
        lines = outs[-1].read_text(encoding="utf-8").strip().splitlines()
        try:
            return dict(json.loads(lines[-1])) if lines else None
        except json.JSONDecodeError:
            return None

    def stderr(self, name: str) -> str:
        """What robot ``name``'s agents wrote on stderr (all incarnations)."""
        return "".join(p.with_suffix(".err").read_text(encoding="utf-8", errors="replace")
                       for p in self._outputs[name] if p.with_suffix(".err").exists())

    def close(self) -> None:
        """Kill every agent still running, close the session and the log, remove temp files."""
        for name in list(self.procs):
            self.kill(name)
        if self.transport is not None:
            self.transport.close()
            self.transport = None
        if self._log is not None:
            self._log.close()
            self._log = None
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> Runner:
        try:
            return self.start()
        except BaseException:
            # __exit__ does not run when __enter__ fails: release what start() acquired.
            self.close()
            raise

    def __exit__(self, *exc: object) -> None:
        self.close()


def run(scenario: str | os.PathLike[str], solution: str | os.PathLike[str], duration: float,
        *, speedup: float = 1.0, log: str | os.PathLike[str] | None = None,
        faults: Faults | Mapping[str, Faults] | None = None, base_port: int | None = None,
        startup: float = 0.5, tracking_margin: float = DEFAULT_TRACKING_MARGIN,
        live: bool = False, agent_args: Sequence[str] = (),
        robot_args: Mapping[str, Sequence[str]] | None = None) -> RunResult:
    """Run every robot of ``scenario`` as its own agent process for ``duration`` simulated s.

    With ``live``, a rich table of the run is shown on the terminal while it runs. Returns the
    monitor's summary (field, minimum separations against clearances, laps) and each agent's.
    """
    runner = Runner(scenario, solution, duration, speedup=speedup, log=log, faults=faults,
                    base_port=base_port, startup=startup, tracking_margin=tracking_margin,
                    agent_args=agent_args, robot_args=robot_args)
    with runner:
        if not live:
            return runner.finish()
        from rich.live import Live

        assert runner.monitor is not None
        with Live(runner.monitor.table(), refresh_per_second=4) as view:
            last = [0.0]

            def tick(m: Monitor) -> None:
                if time.time() - last[0] > 0.25:
                    last[0] = time.time()
                    view.update(m.table())

            result = runner.finish(on_tick=tick)
            view.update(runner.monitor.table())
        return result
