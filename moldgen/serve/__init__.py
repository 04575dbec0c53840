"""``moldgen serve``: a local design page that shows the model live, over a small JSON API.

Optional extra ``[serve]`` (Starlette on uvicorn). Nothing here imports them until
:func:`create_app` or :func:`run` is called, so ``moldgen --help`` stays light.

Layer: beside the catalogue (independent of it), above the build pipeline; it does not import
the CLI (pyproject.toml, ``[tool.importlinter]``).
"""

from __future__ import annotations

import importlib.util

from moldgen.errors import MoldgenError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
REQUIRES = ("starlette", "uvicorn")


def check_installed() -> None:
    """MoldgenError naming the extra when Starlette or uvicorn is missing."""
    missing = [m for m in REQUIRES if importlib.util.find_spec(m) is None]
    if missing:
        raise MoldgenError(f"moldgen serve needs {' and '.join(missing)}: "
                           "pip install 'moldgen-doming[serve]' (in a checkout: "
                           "pip install -e '.[serve]')")


def create_app(**kwargs):
    """The ASGI app (see :func:`moldgen.serve.app.create_app`)."""
    check_installed()
    from moldgen.serve.app import create_app as make

    return make(**kwargs)


def is_loopback(host: str) -> bool:
    return host in ("127.0.0.1", "localhost", "::1") or host.startswith("127.")


def run(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
    """Serve until interrupted. Off loopback (``--host 0.0.0.0``), any Host header is answered:
    the user asked for the network."""
    check_installed()
    import uvicorn

    from moldgen.serve.app import LOOPBACK_HOSTS

    allowed = LOOPBACK_HOSTS + (host,) if is_loopback(host) else None
    app = create_app(allowed_hosts=allowed)
    # An open page keeps an event stream open while a run is under way: stop within seconds.
    uvicorn.run(app, host=host, port=port, log_level="warning", server_header=False,
                access_log=False, timeout_graceful_shutdown=3)
