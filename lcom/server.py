"""``python -m lcom.server``: the command lives in :mod:`lcom.tools.server`."""

if __name__ == "__main__":
    import runpy

    runpy.run_module("lcom.tools.server", run_name="__main__", alter_sys=True)
