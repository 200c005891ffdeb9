"""Launch meshcat's server with its web port bound to one address (127.0.0.1 by default).

meshcat 0.3.2 calls tornado's ``Application.listen(port)`` without an address, which
listens on every interface. This launcher binds the ZeroMQ side to loopback and gives the
web side the address asked for, then runs meshcat's own server loop. It prints the two
URLs on stdout, as meshcat's server does, and nothing else. Its viewer page is meshcat's
with smcpin's additions (the camera's target and the run's clock, see
:mod:`smcpin._viewer_page`).

Run by :class:`smcpin.viewer.MeshcatServer`; not meant to be started by hand, but it
works: ``python -m smcpin._meshcat_server --host 127.0.0.1``.
"""

from __future__ import annotations

import argparse
import signal
import socket
import sys
from typing import Any


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--host", default="127.0.0.1", help="address of the web server (default 127.0.0.1)")
    args = parser.parse_args(argv)

    import tornado.web

    listen = tornado.web.Application.listen

    def listen_on_host(self, port, address=None, **kwargs):  # type: ignore[no-untyped-def]
        return listen(self, port, address=args.host if address is None else address, **kwargs)

    tornado.web.Application.listen = listen_on_host  # type: ignore[method-assign]
    # ZeroMQ stays on loopback, on a port the kernel picks (meshcat counts up from 6000, so a
    # port freed by a server that ended went to the next server started, and a client still
    # connected to the old one talked to the new one)
    bridge = _bridge_class()(zmq_url="tcp://127.0.0.1:*", host="127.0.0.1")
    if args.host in ("", "0.0.0.0", "::"):  # every interface: name the machine for the people it is shared with
        shown = socket.gethostname()
    else:
        shown = f"[{args.host}]" if ":" in args.host else args.host
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    # stop cleanly on SIGTERM (what MeshcatServer.stop sends)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # SIGTERM -> KeyboardInterrupt below
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    sys.exit(0)


def _bridge_class() -> type:
    """meshcat's bridge, serving its viewer page with smcpin's script (the rest as meshcat does)."""
    import os

    import tornado.web
    import zmq
    from meshcat.servers import zmqserver

    from smcpin._viewer_page import with_page_script

    with open(os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML), encoding="utf-8") as fh:
        page = with_page_script(fh.read())

    class Page(tornado.web.RequestHandler):
        def get(self) -> None:
            self.set_header("Content-Type", "text/html; charset=UTF-8")
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.write(page)

    class Bridge(zmqserver.ZMQWebSocketBridge):  # type: ignore[misc]
        def setup_zmq(self, url: str) -> tuple[Any, Any, str]:
            """meshcat's, naming the address bound (the port the kernel chose for ``*``)."""
            sock, stream, _ = super().setup_zmq(url)
            return sock, stream, sock.getsockopt_string(zmq.LAST_ENDPOINT)

        def make_app(self) -> tornado.web.Application:
            return tornado.web.Application(
                [
                    (r"/static/(?:index\.html)?", Page),
                    (
                        r"/static/(.*)",
                        zmqserver.StaticFileHandlerNoCache,
                        {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                    ),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return Bridge


if __name__ == "__main__":
    main()
