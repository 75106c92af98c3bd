"""``python -m lcom.replay``: the command lives in :mod:`lcom.tools.replay`."""

if __name__ == "__main__":
    import runpy

    runpy.run_module("lcom.tools.replay", run_name="__main__", alter_sys=True)
