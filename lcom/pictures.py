"""``python -m lcom.pictures``: the command lives in :mod:`lcom.tools.pictures`."""

if __name__ == "__main__":
    import runpy

    runpy.run_module("lcom.tools.pictures", run_name="__main__", alter_sys=True)
