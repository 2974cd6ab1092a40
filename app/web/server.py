"""``nso-sim serve``: the browser simulator on a viser server.

Each browser tab gets its own view (scene, panels, simulation and loop thread); closing the
tab frees it. With ``shared`` every tab shows and drives one server-wide view (an instructor
watching a trainee). The page is served from the viser wheel: it works offline, no CDN.

The training store (app.training, ``--db``) is opened once per server and shared by the
views (it is thread-safe); the database is chosen on the command line only, never by a
browser. Every message from a browser passes app.web.guard first (its Origin when the
websocket opens, then each message's kind and values), before viser acts on it.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import threading
import time
from dataclasses import dataclass, field

import tyro
import viser

from app.errors import ConfigError, NsoSimError
from app.web.guard import Guard, normalise_origin
from app.web.memory import freeze_survivors, release_memory, return_large_blocks
from app.web.scene import scenario_camera
from app.web.send import install_fast_wire
from app.web.view import View

log = logging.getLogger("nso_sim.web")


@dataclass
class App:
    """The views of one viser server."""

    server: viser.ViserServer
    shared: bool = False
    simulator: bool = True
    fps: float = 45.0
    sim_factory: object = None
    store: object = None
    """The training store (app.training.Store) shared by the views; None: no Training panel."""
    exercises: object = None
    """The exercises offered (name -> Exercise); None: app.training.exercises.EXERCISES."""
    guard: Guard | None = None
    """The checks in front of viser's dispatch (app.web.guard)."""
    views: dict[int, View] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _gone: set[int] = field(default_factory=set)

    def __post_init__(self) -> None:
        if self.shared:
            self.views[-1] = self._new_view(self.server)
            return
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    def _new_view(self, target) -> View:
        return View(target, simulator=self.simulator, fps=self.fps,
                       sim_factory=self.sim_factory, store=self.store, exercises=self.exercises)

    def _connect(self, client: viser.ClientHandle) -> None:
        view = self._new_view(client)
        with self._lock:
            gone = client.client_id in self._gone
            if not gone:
                self.views[client.client_id] = view
        if gone:  # the tab closed while its view was being built
            view.close()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            view = self.views.pop(client.client_id, None)
            if view is None:
                self._gone.add(client.client_id)
        if view is not None:
            view.close()
            release_memory()

    @property
    def shared_view(self) -> View | None:
        return self.views.get(-1)

    def close(self) -> None:
        with self._lock:
            views = list(self.views.values())
            self.views.clear()
        for s in views:
            s.close()


def start(host: str = "127.0.0.1", port: int = 8080, shared: bool = False,
          simulator: bool = True, fps: float = 45.0, verbose: bool = False,
          sim_factory=None, store=None, exercises=None,
          allow_origins: tuple[str, ...] = ()) -> App:
    """Start a server and its views (returns at once; ``stop`` ends both). ``store``: an
    open app.training.Store for the Training panel (the caller closes it after ``stop``).
    ``allow_origins``: web origins allowed besides the server's own (app.web.guard)."""
    install_fast_wire()
    server = viser.ViserServer(host=host, port=port, label="nso-sim", verbose=verbose)
    try:
        guard = Guard(server, allow_origins)
        guard.install()
        server.gui.configure_theme(control_width="large", dark_mode=False,
                                   show_share_button=False)
        cam = scenario_camera("B")  # the first scenario's start, clear of the panel
        server.initial_camera.fov = cam.fov
        server.initial_camera.position = cam.position
        server.initial_camera.look_at = cam.look_at
        return App(server, shared=shared, simulator=simulator, fps=fps, sim_factory=sim_factory,
                   store=store, exercises=exercises, guard=guard)
    except BaseException:
        server.stop()
        raise


def stop(app: App) -> None:
    """Stop every view, then the server (which frees the port)."""
    app.close()
    app.server.stop()


def open_training_store(db: str | None):
    """The training store at ``db`` (None: the default SQLite file); a ConfigError (the
    ``--db`` option is unusable) with the reason when it cannot be opened (the command line
    prints it as one error line, exit 2)."""
    from app.training import default_db_path, open_store

    try:
        return open_store(db)
    except NsoSimError as exc:
        where = db if db is not None else str(default_db_path())
        raise ConfigError(f"cannot open the training database {where!r}: {exc}") from None


def worker_count(workers: int, shared: bool) -> int:
    """The number of server processes: ``workers``, or (0) one per CPU, at most 8; always one
    with ``shared`` (every tab drives the same robot). ConfigError when out of range."""
    if isinstance(workers, bool) or not isinstance(workers, int) or not 0 <= workers <= 64:
        raise ConfigError(f"--workers must be 0 (one per CPU) or 1..64, got {workers!r}")
    if shared:
        if workers > 1:
            raise ConfigError("--shared drives one robot from every tab: it runs one process "
                              "(leave --workers out or give 1)")
        return 1
    return workers or max(1, min(8, os.cpu_count() or 1))


def _warm_up() -> None:
    """Load what every tab needs (the simulation's compiled kernels, MuJoCo's model, the
    training UI) once at start-up: the first tab opens as fast as the next ones, and what is
    loaded stays out of the garbage collector's work (app.web.memory)."""
    from app.web import simloop
    from app.web.training import replay, ui  # noqa: F401  (imported for their modules)

    sim = simloop.default_factory()
    sim.step(2)
    sim.history(0.01)


def start_serving(host: str, port: int, shared: bool, store, verbose: bool,
                  allow_origin: tuple[str, ...]) -> App:
    """What ``serve`` (and each worker of the front) does before it starts the server: memory
    settings, the warm-up; then :func:`start`."""
    return_large_blocks()
    _warm_up()
    freeze_survivors()
    return start(host=host, port=port, shared=shared, store=store, verbose=verbose,
                 allow_origins=allow_origin)


def serve(host: str = "127.0.0.1", port: int = 8080, shared: bool = False,
          db: str | None = None, verbose: bool = False,
          allow_origin: tyro.conf.UseAppendAction[tuple[str, ...]] = (),
          workers: int = 0) -> None:
    """Start the browser simulator and print its URL (Ctrl-C stops it).

    Args:
        host: Address to bind. The default 127.0.0.1 serves this machine only; 0.0.0.0 exposes
            the simulator to the whole network (anyone who can reach this machine can use it).
        port: Port to bind (when busy, viser takes the next free one; the printed URL is right).
        shared: Make every browser tab share one robot (an instructor watching a trainee)
            instead of giving each tab its own simulation.
        db: Training database: an SQLite file or a postgresql:// URL (default:
            ~/.local/share/nso-sim/nso-sim.sqlite). Trainees, trials and ROM profiles live
            there; it is opened once and shared by every tab.
        verbose: Debug output (viser's own messages, every refused input) in the log.
        allow_origin: A web origin, https://host[:port], whose pages may connect besides the
            server's own. Pages of other sites are refused (cross-site websocket hijacking); a
            page is the server's own when its Origin's host and port equal the request's Host,
            which holds behind a reverse proxy that forwards the browser's Host (nginx:
            proxy_set_header Host $http_host).
        workers: Server processes (0: one per CPU, at most 8). With more than one, the port is
            a small front that hands each new tab to the process with the fewest tabs (each
            process runs its tabs on one core); 1: one process, as with --shared.

    Ctrl-C or SIGTERM (``docker stop``) stops it: the tabs' trials in progress are not saved,
    the database is closed.
    """
    if not 0 <= port <= 65535:
        raise ConfigError(f"port must be in 0..65535 (0 = any free port), got {port}")
    n_workers = worker_count(workers, shared)
    for origin in allow_origin:
        normalise_origin(origin)  # a bad --allow-origin is one error line, before anything
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    store = open_training_store(db)  # opened (and migrated) once, here, before any worker
    if n_workers > 1:
        log.info("training data in %s (%s)", store.url, store.backend)
        store.close()
        _serve_front(host, port, n_workers, db, verbose, tuple(allow_origin))
        return
    try:
        app = start_serving(host, port, shared, store, verbose, tuple(allow_origin))
    except BaseException:
        store.close()
        raise
    _announce(host, app.server.get_port())
    mode = "one shared robot for every tab" if shared else "one simulation per browser tab"
    log.info("%s; Ctrl-C to stop", mode)
    log.info("training data in %s (%s)", store.url, store.backend)
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        while True:
            time.sleep(3600.0)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        stop(app)
        store.close()


def _interrupt(signum, frame) -> None:
    """SIGTERM stops the server as Ctrl-C does."""
    raise KeyboardInterrupt(f"signal {signum}")


def _announce(host: str, bound: int) -> None:
    """Print the URL to open (and warn when every interface listens)."""
    if host in ("0.0.0.0", "::", ""):
        log.warning("listening on all interfaces: anyone on the network can use this "
                    "simulator (there is no authentication)")
        print(f"nso-sim: open http://{socket.gethostname()}:{bound}/ "
              f"(or http://127.0.0.1:{bound}/ on this machine)", flush=True)
    else:
        shown = f"[{host}]" if ":" in host else host
        print(f"nso-sim: open http://{shown}:{bound}/", flush=True)


def _serve_front(host: str, port: int, workers: int, db: str | None, verbose: bool,
                 allow_origin: tuple[str, ...]) -> None:
    """Run the front (app.web.front) until Ctrl-C or SIGTERM; the workers stop with it."""
    import asyncio

    from app.web.front import Front

    front = Front(host, port, workers, db, verbose, allow_origin)

    def ready(bound: int) -> None:
        _announce(host, bound)
        log.info("%d server processes, one simulation per browser tab; Ctrl-C to stop",
                 workers)

    async def main() -> None:
        task = asyncio.current_task()
        assert task is not None
        asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, task.cancel)
        await front.run(ready)

    try:
        asyncio.run(main())
    except (KeyboardInterrupt, asyncio.CancelledError):
        pass
    finally:
        front.stop_workers()
