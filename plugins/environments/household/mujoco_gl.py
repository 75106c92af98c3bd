"""Importing MuJoCo with an offscreen GL backend, and the errors that say what to install or set.

``MUJOCO_GL`` chooses the backend (default ``egl`` here); a missing backend
raises :class:`RenderBackendError` naming the fix. Used by the renderer
(:mod:`.render`) and by the asset reader (:mod:`.meshes`), which compiles
models without rendering them.
"""

from __future__ import annotations

import os


class RenderBackendError(RuntimeError):
    """No usable OpenGL backend for MuJoCo offscreen rendering."""


_HELP = (
    "MuJoCo needs an offscreen OpenGL backend. Set MUJOCO_GL=egl (needs libEGL, e.g. "
    "`apt-get install libegl1 libgl1`; works on CPU-only machines with Mesa) or MUJOCO_GL=osmesa "
    "(`apt-get install libosmesa6`; software rendering). Current MUJOCO_GL={gl!r}."
)


def import_mujoco():
    """Import mujoco with ``MUJOCO_GL`` defaulting to ``egl``; a clear error if the setting is invalid."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except RuntimeError as e:  # mujoco raises RuntimeError for an invalid MUJOCO_GL value
        raise RenderBackendError(f"{e}. " + _HELP.format(gl=os.environ.get("MUJOCO_GL"))) from None
    except ModuleNotFoundError as e:
        raise RenderBackendError(f"cannot import mujoco ({e}); `pip install mujoco`") from None
    except Exception as e:  # noqa: BLE001 - a backend whose library is missing fails inside PyOpenGL
        raise RenderBackendError(f"importing mujoco with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} failed "
                                 f"({type(e).__name__}: {e}). " + _HELP.format(gl=os.environ.get("MUJOCO_GL"))) from None
    return mujoco


def make_gl_context(width: int, height: int):
    """Create and make current an offscreen GL context, or raise :class:`RenderBackendError`."""
    mujoco = import_mujoco()
    gl = os.environ.get("MUJOCO_GL")
    backend = getattr(mujoco.GLContext, "__module__", "")
    if backend.endswith("glfw") and not os.environ.get("DISPLAY"):
        # mujoco picks its backend at import: it was imported before MUJOCO_GL was set
        raise RenderBackendError(
            "mujoco was imported with its windowed GLFW backend and there is no display; set MUJOCO_GL=egl "
            "(or osmesa) in the environment before anything imports mujoco. " + _HELP.format(gl=gl))
    try:
        ctx = mujoco.GLContext(width, height)
        ctx.make_current()
        return ctx
    except Exception as e:  # noqa: BLE001 - every backend fails differently (ImportError, AttributeError, EGLError)
        raise RenderBackendError(f"could not create a GL context ({type(e).__name__}: {e}). "
                                 + _HELP.format(gl=gl)) from None
