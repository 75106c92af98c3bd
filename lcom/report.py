"""``python -m lcom.report``: the command lives in :mod:`lcom.tools.report`."""

if __name__ == "__main__":
    import runpy

    runpy.run_module("lcom.tools.report", run_name="__main__", alter_sys=True)
