"""``python -m lcom.stats``: the command lives in :mod:`lcom.tools.stats`."""

if __name__ == "__main__":
    import runpy

    runpy.run_module("lcom.tools.stats", run_name="__main__", alter_sys=True)
