"""A meshcat server bound to the loopback interface only (meshcat's own listens on every interface).

It runs in its own session and exits when its parent dies, however it dies: it watches a pipe only the parent holds.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..exceptions import ExecutorError

if TYPE_CHECKING:
    import tornado.web

HOST = "127.0.0.1"


def _exit_on_eof(fd: int) -> None:  # pragma: no cover - runs in the server subprocess
    """Exit this process when the pipe ``fd`` reaches end of file (every write end is closed)."""
    try:
        while os.read(fd, 512):
            pass
    finally:
        os._exit(0)


def _main(argv: list[str]) -> None:  # pragma: no cover - runs in the server subprocess
    if argv[:1] == ["--parent-fd"]:
        threading.Thread(target=_exit_on_eof, args=(int(argv[1]),), name="parent-watch", daemon=True).start()
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> tornado.web.Application:
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=HOST, **kw)
            return app

    bridge = LoopbackBridge(host=HOST)
    print(f"zmq_url={bridge.zmq_url}", flush=True)  # noqa: T201 (read by MeshcatServer.start)
    print(f"web_url={bridge.web_url}", flush=True)  # noqa: T201
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


@dataclass
class MeshcatServer:
    """A running loopback meshcat server; ``lifeline`` is the write end of the pipe it watches (-1 once closed)."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str
    lifeline: int = field(default=-1, repr=False)

    @classmethod
    def start(cls, timeout: float = 30.0) -> MeshcatServer:
        """Start the server and wait for its addresses."""
        read_end, lifeline = os.pipe()
        try:
            proc = subprocess.Popen(
                [sys.executable, "-u", "-m", "hand_design.viz.server", "--parent-fd", str(read_end)],
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
                start_new_session=True,
                pass_fds=(read_end,),
            )
        except BaseException:
            os.close(lifeline)
            raise
        finally:
            os.close(read_end)
        server = cls(proc, "", "", lifeline)
        try:
            urls: dict[str, str] = {}
            assert proc.stdout is not None
            while len(urls) < 2:
                line = proc.stdout.readline()
                if not line:
                    proc.wait(timeout=timeout)
                    raise ExecutorError(f"the meshcat server exited with status {proc.returncode}")
                key, _, value = line.strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
        except BaseException:
            server.stop()
            raise
        server.zmq_url, server.web_url = urls["zmq_url"], urls["web_url"]
        return server

    def stop(self) -> None:
        """Stop the server and reap it (no orphan is left)."""
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        if self.lifeline >= 0:
            os.close(self.lifeline)
            self.lifeline = -1

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


if __name__ == "__main__":  # pragma: no cover
    _main(sys.argv[1:])
