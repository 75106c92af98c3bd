"""``python -m lcom.train``: the command lives in :mod:`lcom.tools.train`."""

if __name__ == "__main__":
    import runpy

    runpy.run_module("lcom.tools.train", run_name="__main__", alter_sys=True)
