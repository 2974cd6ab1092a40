"""The training side of a view: trials, score card, history, replay and ROM profiles.

Driven by the view's loop thread only (app.web.view): ``commands`` applies what the
Training panel queued (app.web.training.panel), ``frame`` ticks the trial recorder
(app.training.recorder) and draws. The store is the server's, shared by every view.

Decisions:

* **Start** resets the simulation to the scenario's start, lets the robot settle in the hand for
  SETTLE_S of simulated time (computed at once: on the real robot the tip sags up to ~7 mm in
  the first half second after a reset, which would start the clock by itself), then starts the
  recorder. The trial's clock starts when the tip first leaves the start by 5 mm
  (app.training.recorder). With a ROM profile its scenario, strategy, ROM (relative to the
  scenario's ns0) and gains are applied; without one, the trial's strategy and the scenario's
  own ROM (A 100°, B 20°, centred on ns0), with the gains set in the "ROM and controller"
  folder.
* **Pause** freezes the physics (``SimLoop.set_paused``, reason "trial": the robot does not
  move, the hand gizmo does not drive it) and the scoring, until Resume. Switching to the
  explorer or the compare mode pauses the trial (and it stays paused on the way back). A
  reset from the Simulation folder, or closing the tab, aborts it: nothing of it is stored;
  trials stored before are untouched.
* **Replay** plays a stored trial with a ghost robot at real speed (app.web.training.replay);
  the live simulation waits meanwhile.
"""

from __future__ import annotations

import io
import re
import time

import numpy as np

from app.errors import InputError, NsoSimError, StateError
from app.training import NotFound, RomProfile, Store, Trial
from app.training.exercises import EXERCISES, Exercise
from app.training.recorder import START_MOVE_M, RecorderStatus, TrialRecorder, TrialResult
from app.web.inputs import Command
from app.web.text import escape_md, set_markdown
from app.web.training import text as tv
from app.web.training.panel import TrainingPanel
from app.web.training.replay import Replay
from app.web.training.scene import TrainingScene, skull_sphere

STATUS_PERIOD = 0.1  # [s] between two updates of the status line and progress bar
SETTLE_S = 1.0  # [s] of simulated time the robot settles in the hand at Start
_BAR = {"running": "blue", "paused": "yellow", "aborted": "gray", "idle": "gray"}


class Training:
    """Training for one view (a tab, or the shared view); see the module docstring."""

    def __init__(self, view, store: Store, exercises: dict[str, Exercise] | None = None,
                 order: float | None = None) -> None:
        self.view = view
        self.store = store
        self.exercises = dict(EXERCISES if exercises is None else exercises)
        self._by_title = {e.title: e for e in self.exercises.values()}
        self.rec = TrialRecorder(store)
        with view.target.atomic():
            self.panel = TrainingPanel(view.target, view.inputs, tuple(self._by_title),
                                       order=order)
            self.scene = TrainingScene(view.target)
        self.replay: Replay | None = None
        self._trials: list[Trial] = []
        self._labels: dict[str, int] = {}
        self._profiles: dict[str, RomProfile] = {}
        self._state: str | None = None
        self._result: TrialResult | None = None
        self._plotted: int | None = None
        self._next_status = 0.0
        self._replay_text_at = 0.0
        self._frozen = False  # the physics is paused for the trial
        self._guard(self._start_up)

    def _start_up(self) -> None:
        """Fill the lists; the trainee chosen is the one who trained last (a reopened tab
        shows their history)."""
        sessions = self.store.list_sessions()
        names = {t.id: t.name for t in self.store.list_trainees()}
        self._refresh_trainees(names.get(sessions[-1].trainee_id) if sessions else None)
        self._refresh_profiles()
        self._exercise()
        self._show_buttons()

    # --- helpers ---------------------------------------------------------------------------------

    @property
    def trainee(self) -> str | None:
        value = self.panel.trainee.value
        return None if value == tv.NO_TRAINEE else value

    def _notify(self, text: str, error: bool = True) -> None:
        self.view.panels.notify(text, error=error)

    def _guard(self, fn, *args, **kwargs) -> None:
        """Run ``fn``; a refusal (storage, validation, state) becomes a message on the page."""
        try:
            fn(*args, **kwargs)
        except NsoSimError as e:
            self._notify(str(e))

    def _text(self, handle, key: str, content: str) -> None:
        self.view.panels.text(handle, f"training.{key}", content)

    @property
    def _active(self) -> bool:
        return self.rec.state in ("running", "paused")

    def _show_buttons(self) -> None:
        self.panel.show_buttons(self.rec.state, self.replay is not None)
        if not self._active:
            locked = self.panel.profile.value != tv.NO_PROFILE
            self.panel.strategy.disabled = self.panel.scenario.disabled = locked

    # --- commands from the panel -----------------------------------------------------------------

    def commands(self, commands: list[Command]) -> None:
        """Apply the queued commands (before the simulation's own, see SimLoop.frame)."""
        for cmd in commands:
            if cmd.name == "reset" and self._active:
                self.rec.abort("the simulation was reset: trial aborted")
                self.scene.show_path(None)
            if cmd.name != "training":
                continue
            args = dict(cmd.args)
            action = args.pop("action")
            handler = getattr(self, f"_do_{action}", None)
            if handler is not None:
                self._guard(handler, **args)
                self._show_buttons()
        self._sync_pause()

    def _sync_pause(self) -> None:
        """A paused trial freezes the simulation; any other state releases it."""
        paused = self.rec.state == "paused"
        if paused != self._frozen:
            self._frozen = paused
            self.view.sim_loop.set_paused(paused, "trial")

    def _do_trainee(self) -> None:
        self._refresh_history()

    def _do_add_trainee(self) -> None:
        found = self.store.get_or_create_trainee(self.panel.new_trainee.value)
        self.panel.new_trainee.value = ""
        self._refresh_trainees(found.name)

    def _do_exercise(self) -> None:
        self._exercise()

    def _do_profile(self) -> None:
        prof = self._profiles.get(self.panel.profile.value)
        if prof is not None:
            self.panel.strategy.value = prof.settings.strategy.upper()
            self.panel.scenario.value = prof.settings.scenario

    def _do_start(self) -> None:
        if self.replay is not None:
            self._stop_replay("")
        name = self.trainee
        if name is None:
            raise InputError("add or choose a trainee first")
        if self.view.inputs.snapshot().mode != "sim":
            raise StateError("trials run in hand-guiding mode")
        ex = self._by_title[self.panel.exercise.value]
        loop = self.view.sim_loop
        prof = self._profiles.get(self.panel.profile.value)
        if prof is not None:
            self._apply_profile(self.store.get_profile(prof.name))
        else:
            loop.reset(self.panel.scenario.value)
            loop.sim.configure(strategy=self.panel.strategy.value, rom_width=None,
                               rom_center=None)
            loop.sync_panels()
        loop.sim.step(int(round(SETTLE_S * 1e3)))  # 1 ms steps: the robot settles in the hand
        placed = self.rec.start(loop.sim, ex, name, profile=None if prof is None else prof.name,
                                settings={"ui": "web"})
        self.scene.show_path(tv.DrawnPath.of(placed.points, placed.targets,
                                             target_s=placed.target_s), ex.dwell_radius_m,
                             sphere=skull_sphere(placed, loop.sim.scenario.T_base_tool))
        self.scene.focus(placed.points, self.view.scene.clients())
        for h in (self.panel.card, self.panel.plot_distance, self.panel.plot_ns):
            h.visible = False
        self._result = None
        self._next_status = 0.0

    def _do_pause(self) -> None:
        self.rec.pause()

    def _do_resume(self) -> None:
        self.rec.resume()

    def _do_abort(self) -> None:
        self.rec.abort("aborted: nothing stored")
        self.scene.show_path(None)

    def _do_trend(self) -> None:
        self._trend()

    def _do_replay(self) -> None:
        if self._active:
            raise StateError("finish or abort the trial first")
        if self.view.inputs.snapshot().mode != "sim":
            raise StateError("replays run in hand-guiding mode")
        trial_id = self._labels.get(self.panel.trial.value)
        if trial_id is None:
            raise InputError("no stored trial to replay")
        if self.replay is not None:
            self._stop_replay("")
        self.replay = Replay(self.view, self.scene, self.store.load_trial(trial_id),
                             self.store.load_series(trial_id))

    def _do_stop_replay(self) -> None:
        self._stop_replay("replay stopped")

    def _do_download(self, client=None) -> None:
        if self.trainee is None:
            raise InputError("no trainee chosen")
        self._download(client, self.trainee)

    def _do_download_all(self, client=None) -> None:
        self._download(client, None)

    def _do_delete_trainee_ask(self) -> None:
        name = self.trainee
        if name is None:
            raise InputError("no trainee chosen")
        n = len(self._trials)
        self.panel.confirm("Delete trainee", f"Delete **{escape_md(name)}** and their {n} "
                           f"stored trial{'s' * (n != 1)}? This cannot be undone.",
                           "Delete trainee and trials", "delete_trainee", trainee=name)

    def _do_delete_trainee(self, trainee: str) -> None:
        name = trainee
        self.panel.close_modal()
        if self._active:
            raise StateError("abort the trial first")
        self.store.delete_trainee(name)
        # the recorder keeps a session of the trainee it last recorded: start afresh
        self.rec.close()
        self.rec = TrialRecorder(self.store)
        self._refresh_trainees(None)
        self._notify(f"deleted trainee {name} and their trials", error=False)

    def _do_close_modal(self) -> None:
        self.panel.close_modal()

    def _do_profile_pick(self) -> None:
        self._profile_text()

    def _do_profile_load(self) -> None:
        if self._active:
            raise StateError("a trial is running: abort it first")
        if self.replay is not None:
            self._stop_replay("")
        prof = self.store.get_profile(self.panel.profile_pick.value)
        self._apply_profile(prof)
        self._notify(f"profile {prof.name} loaded: scenario {prof.settings.scenario}, "
                     f"{prof.settings.strategy.upper()}{self._load_layout(prof)}", error=False)

    def _load_layout(self, prof: RomProfile) -> str:
        """A profile's OR layout into the plan folder (validated); what was done, in words."""
        plan = self.view.plan
        if prof.layout is None or plan is None:
            return ""
        from app.planning import ORLayout

        try:
            layout = ORLayout.from_dict(prof.layout)
        except NsoSimError as e:
            return f"; its layout was not loaded: {e}"
        plan.editor.load(layout, prof.settings.scenario)
        return f", with its layout ({len(layout.obstacles)} obstacles) in Plan the ROM"

    def _do_profile_save(self) -> None:
        sim = self.view.sim_loop.sim
        settings = tv.settings_from_config(sim.config, sim.state.ns0, sim.scenario.rom_width)
        prof = self.store.create_profile(self.panel.profile_name.value, settings,
                                         self.panel.profile_procedure.value)
        self.panel.profile_name.value = ""
        self._refresh_profiles(prof.name)
        self._notify(f"profile {prof.name} saved", error=False)

    def _do_profile_rename(self) -> None:
        prof = self.store.rename_profile(self.panel.profile_pick.value,
                                         self.panel.profile_new_name.value)
        self.panel.profile_new_name.value = ""
        self._refresh_profiles(prof.name)

    def _do_profile_delete_ask(self) -> None:
        name = self.panel.profile_pick.value
        prof = self._profiles.get(name)
        if prof is None or prof.builtin:
            self.store.delete_profile(name)  # raises the store's reason (built in, not found)
        self.panel.confirm("Delete ROM profile", f"Delete the ROM profile "
                           f"**{escape_md(name)}**?", "Delete profile", "profile_delete",
                           profile=name)

    def _do_profile_delete(self, profile: str) -> None:
        self.panel.close_modal()
        self.store.delete_profile(profile)
        self._refresh_profiles()

    # --- applying settings -----------------------------------------------------------------------

    def _apply_profile(self, prof: RomProfile) -> None:
        loop = self.view.sim_loop
        loop.reset(prof.settings.scenario)
        changes, ignored = tv.profile_changes(prof.settings, loop.sim.state.ns0,
                                              tv.config_fields(loop.sim.config))
        loop.sim.configure(**changes)
        loop.sync_panels()
        if ignored:
            self._notify(f"profile {prof.name}: unknown gains ignored: {', '.join(ignored)}")

    def _download(self, client, trainee: str | None) -> None:
        buf = io.StringIO()
        n = self.store.export_csv(buf, trainee)
        slug = re.sub(r"[^A-Za-z0-9_-]+", "_", trainee)[:40] if trainee else "all"
        name = f"nso-sim-trials-{slug}-{time.strftime('%Y%m%d-%H%M%S')}.csv"
        target = client if client is not None else self.view.target
        target.send_file_download(name, buf.getvalue().encode(), save_immediately=True)
        self._notify(f"{n} trial{'s' * (n != 1)} exported to {name}", error=False)

    # --- refreshing lists ------------------------------------------------------------------------

    def _refresh_trainees(self, select: str | None) -> None:
        names = tuple(t.name for t in self.store.list_trainees())
        keep = select if select is not None else self.trainee
        self.panel.set_options(self.panel.trainee, names or (tv.NO_TRAINEE,),
                               keep if keep in names else (names[0] if names else None))
        self._refresh_history()

    def _refresh_history(self, newest: bool = False) -> None:
        name = self.trainee
        try:
            self._trials = self.store.list_trials(name) if name is not None else []
        except NotFound:  # deleted in another tab
            self._refresh_trainees(None)
            return
        self._text(self.panel.history, "history",
                   tv.history_markdown(self._trials, self.exercises, name))
        self._labels = {tv.trial_label(t, self.exercises): t.id for t in reversed(self._trials)}
        options = tuple(self._labels) or (tv.NO_TRIAL,)
        self.panel.set_options(self.panel.trial, options, options[0] if newest else None)
        self._trend()

    def _trend(self) -> None:
        ex = self._by_title.get(self.panel.trend_exercise.value)
        label = self.panel.trend_score.value
        score = tv.TREND_SCORES.get(label, label)
        x, y, _ = tv.trend(self._trials, score, None if ex is None else ex.name)
        if len(x) == 0:
            x, y = np.zeros(2), np.zeros(2)
        self.panel.plot_trend.data = (x, y)
        self.panel.plot_trend.title = f"{label} per trial"

    def _refresh_profiles(self, select: str | None = None) -> None:
        self._profiles = {p.name: p for p in self.store.list_profiles()}
        names = tuple(self._profiles)
        self.panel.set_options(self.panel.profile, (tv.NO_PROFILE, *names))
        self.panel.set_options(self.panel.profile_pick, names or (tv.NO_PROFILE,), select)
        self._profile_text()

    def _profile_text(self) -> None:
        prof = self._profiles.get(self.panel.profile_pick.value)
        self._text(self.panel.profile_text, "profile",
                   tv.profile_markdown(prof) if prof is not None else "No profile.")

    def _exercise(self) -> None:
        ex = self._by_title[self.panel.exercise.value]
        self._text(self.panel.exercise_text, "exercise",
                   f"{ex.description} About {ex.nominal_s:.0f} s; time-out "
                   f"{ex.timeout_s:.0f} s.")

    # --- the frame -------------------------------------------------------------------------------

    def on_mode(self, mode: str) -> None:
        """The view enters ``mode``: the explorer or the compare mode pauses a trial and ends
        a replay."""
        if mode != "sim":
            if self.replay is not None:
                self._stop_replay(f"replay stopped ({mode})")
            if self.rec.state == "running":
                self.rec.pause()
            self._show_buttons()
        self._sync_pause()

    def frame(self) -> None:
        """Tick the recorder (or the replay) and publish."""
        if self.replay is not None:
            self._replay_frame()
            return
        sim = self.view.sim_loop.sim
        st = self.rec.tick(sim)
        self._sync_pause()
        now = time.perf_counter()
        with self.view.target.atomic():
            if st.state != self._state:
                self._state = st.state
                self._next_status = 0.0
                self._show_buttons()
            if st.state in ("running", "paused"):
                axis = sim.state.T_base_tool[:3, 2] if st.dwell_fraction > 0 else None
                self.scene.show_progress(st.s, st.targets_done, st.dwell_fraction, axis)
            if now >= self._next_status:
                self._next_status = now + STATUS_PERIOD
                self._status(st)
            if st.result is not None and st.result is not self._result:
                self._result = st.result
                self.scene.show_progress(st.s, st.targets_done)
                self._guard(self._card, st.result)

    def _status(self, st: RecorderStatus) -> None:
        if st.exercise is None:
            text = ("Choose a trainee, an exercise and a set-up, then **Start**: the robot goes "
                    "back to the scenario's start. Then drag the instrument (the hand gizmo) "
                    "along the path, from its start to its end.")
        else:
            title = tv.exercise_title(st.exercise, self.exercises)
            state = {"paused": "paused (the robot is frozen)"}.get(st.state, st.state)
            if st.waiting:  # the message line says when the clock starts
                state = f"waiting for the first {START_MOVE_M * 1e3:.0f} mm" + (
                    ", paused (the robot is frozen)" if st.state == "paused" else "")
            parts = [f"**{escape_md(title)}**", state, f"{100 * st.fraction:.0f} %",
                     f"{st.elapsed_s:.1f} s (time-out {st.timeout_s:.0f} s)"]
            if st.targets_total:
                parts.append(f"targets held {st.targets_done}/{st.targets_total}")
            if st.state in ("running", "paused"):
                parts.append(f"{1e3 * st.distance_m:.1f} mm from the path")
            text = " · ".join(parts) + f"  \n{escape_md(st.message)}"
        self._text(self.panel.status, "status", text)
        bar = self.panel.progress
        value = round(100.0 * st.fraction, 1)
        if bar.value != value:
            bar.value = value
        colour = _BAR.get(st.state, "blue")
        if st.state == "finished" and st.result is not None:
            colour = "green" if st.result.card.overall else "red"
        if bar.color != colour:
            bar.color = colour

    def _card(self, result: TrialResult) -> None:
        trial = result.trial
        if trial is not None:
            saved = (f"Stored: trial {trial.number} of this exercise, scenario and strategy for "
                     f"**{escape_md(trial.trainee)}** (id {trial.id}).")
        elif result.error is not None:
            saved = f"⚠ **Not stored**: {escape_md(result.error)}"
        else:
            saved = "Saving…"
        c = result.card
        set_markdown(self.panel.card, tv.score_card_markdown(
            c.as_rows(), c.overall, result.completed, saved, c.extra.get("smoothness_ref")))
        self.panel.card.visible = True
        if trial is not None and self._plotted != trial.id:
            self._plotted = trial.id
            distance, ns = tv.card_plots(self.store.load_series(trial.id))
            self.panel.plot_distance.data = distance
            self.panel.plot_ns.data = ns
            self.panel.plot_distance.visible = self.panel.plot_ns.visible = True
            if self.trainee == trial.trainee:
                self._refresh_history(newest=True)
            else:
                self._refresh_trainees(trial.trainee)

    # --- replay ----------------------------------------------------------------------------------

    def _replay_frame(self) -> None:
        r = self.replay
        if r is None:
            return
        with self.view.target.atomic():
            if not r.frame():
                self._stop_replay(f"replay of trial #{r.trial.id} finished")
                self._show_buttons()
                return
            now = time.perf_counter()
            if now >= self._replay_text_at:
                self._replay_text_at = now + STATUS_PERIOD
                title = tv.exercise_title(r.trial.data.exercise, self.exercises)
                self._text(self.panel.replay_text, "replay",
                           f"Replaying trial #{r.trial.id} ({escape_md(title)}, "
                           f"{escape_md(r.trial.trainee)}): {r.shown_s:.1f} s of "
                           f"{r.duration_s:.1f} s")
        self.view.target.flush()

    def _stop_replay(self, message: str) -> None:
        replay, self.replay = self.replay, None
        if replay is not None:
            replay.stop()
            self._text(self.panel.replay_text, "replay", message)

    def close(self) -> None:
        """The tab closed: abort a trial in progress (nothing stored), end the session."""
        self.replay = None
        self.rec.close()
