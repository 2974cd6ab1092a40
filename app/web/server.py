"""``nso-sim serve``: the browser simulator on a viser server.

Each browser tab gets its own session (scene, panels, simulation and loop thread); closing the
tab frees it. With ``shared`` every tab shows and drives one server-wide session (an instructor
watching a trainee). The page is served from the viser wheel: it works offline, no CDN.
"""

from __future__ import annotations

import importlib.util
import socket
import threading
import time
from dataclasses import dataclass, field

import viser

from app.web.session import Session


@dataclass
class App:
    """The sessions of one viser server."""

    server: viser.ViserServer
    shared: bool = False
    simulator: bool = True
    fps: float = 45.0
    sim_factory: object = None
    sessions: dict[int, Session] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _gone: set[int] = field(default_factory=set)

    def __post_init__(self) -> None:
        if self.shared:
            self.sessions[-1] = self._new_session(self.server)
            return
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    def _new_session(self, target) -> Session:
        return Session(target, simulator=self.simulator, fps=self.fps,
                       sim_factory=self.sim_factory)

    def _connect(self, client: viser.ClientHandle) -> None:
        session = self._new_session(client)
        with self._lock:
            gone = client.client_id in self._gone
            if not gone:
                self.sessions[client.client_id] = session
        if gone:  # the tab closed while its session was being built
            session.close()

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
            if session is None:
                self._gone.add(client.client_id)
        if session is not None:
            session.close()

    @property
    def shared_session(self) -> Session | None:
        return self.sessions.get(-1)

    def close(self) -> None:
        with self._lock:
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for s in sessions:
            s.close()


def start(host: str = "127.0.0.1", port: int = 8080, shared: bool = False,
          simulator: bool = True, fps: float = 45.0, verbose: bool = False,
          sim_factory=None) -> App:
    """Start a server and its sessions (returns at once; ``stop`` ends both)."""
    server = viser.ViserServer(host=host, port=port, label="nso-sim", verbose=verbose)
    server.gui.configure_theme(control_width="large", dark_mode=False, show_share_button=False)
    server.initial_camera.position = (1.3, 0.05, 0.95)
    server.initial_camera.look_at = (0.2, 0.2, 0.35)
    try:
        return App(server, shared=shared, simulator=simulator, fps=fps, sim_factory=sim_factory)
    except BaseException:
        server.stop()
        raise


def simulator_available() -> bool:
    """Whether app.sim (the MuJoCo simulation) is installed; without it only the explorer runs."""
    return importlib.util.find_spec("app.sim") is not None


def stop(app: App) -> None:
    """Stop every session, then the server (which frees the port)."""
    app.close()
    app.server.stop()


def serve(host: str = "127.0.0.1", port: int = 8080, shared: bool = False) -> None:
    """Start the browser simulator and print its URL (Ctrl-C stops it).

    Args:
        host: Address to bind. The default 127.0.0.1 serves this machine only; 0.0.0.0 exposes
            the simulator to the whole network (anyone who can reach this machine can use it).
        port: Port to bind (when busy, viser takes the next free one; the printed URL is right).
        shared: Make every browser tab share one robot (an instructor watching a trainee)
            instead of giving each tab its own simulation.
    """
    app = start(host=host, port=port, shared=shared, simulator=simulator_available())
    bound = app.server.get_port()
    if host in ("0.0.0.0", "::", ""):
        print("WARNING: listening on all interfaces: anyone on the network can use this "
              "simulator (there is no authentication).")
        print(f"nso-sim: open http://{socket.gethostname()}:{bound}/ "
              f"(or http://127.0.0.1:{bound}/ on this machine)", flush=True)
    else:
        shown = f"[{host}]" if ":" in host else host
        print(f"nso-sim: open http://{shown}:{bound}/", flush=True)
    mode = "one shared robot for every tab" if shared else "one simulation per browser tab"
    print(f"nso-sim: {mode}; Ctrl-C to stop.", flush=True)
    try:
        while True:
            time.sleep(3600.0)
    except KeyboardInterrupt:
        pass
    finally:
        stop(app)
