#!/usr/bin/env python3
"""Executes a Jupyter notebook with nbclient, as CI does with examples/notebook.ipynb.

    PYTHONPATH=build/python /usr/bin/python3 scripts/run_notebook.py examples/notebook.ipynb --out /tmp/nb

The kernel is this interpreter (sys.executable) with this process's environment (PYTHONPATH with the built
module): a temporary kernelspec under a name of its own, so no installed `python3` kernelspec (another Python,
a virtualenv) is picked instead. The notebook gets RIVERMETRY_NOTEBOOK_OUT=<out> and writes its outputs there;
the executed copy (outputs and figures) is saved as <out>/<name>.executed.ipynb, also when a cell fails.
Exit status 0 when every cell ran; 1 with the failing cell's traceback printed on stderr otherwise.
"""
import argparse
import json
import os
import pathlib
import re
import sys
import tempfile
import time

KERNEL_NAME = "rivermetry-notebook-python"


def write_kernelspec(root):
    """A kernelspec running this interpreter's ipykernel; returns the folder to put first on JUPYTER_PATH."""
    d = pathlib.Path(root) / "kernels" / KERNEL_NAME
    d.mkdir(parents=True)
    spec = {"argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
            "display_name": "Python 3 (%s)" % sys.executable, "language": "python"}
    (d / "kernel.json").write_text(json.dumps(spec, indent=1))
    return str(root)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("notebook", type=pathlib.Path)
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path("notebook_run"),
                    help="output folder (RIVERMETRY_NOTEBOOK_OUT of the notebook; the executed copy goes here)")
    ap.add_argument("--timeout", type=int, default=600, help="seconds per cell (default 600)")
    args = ap.parse_args()

    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellExecutionError, CellTimeoutError

    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    nb = nbformat.read(str(args.notebook), as_version=4)
    executed = out / (args.notebook.stem + ".executed.ipynb")

    with tempfile.TemporaryDirectory(prefix="rivermetry_nb_") as tmp:
        # The kernel inherits os.environ: the kernelspec first on JUPYTER_PATH, the notebook's output folder, and
        # IPython/Jupyter state in the temporary folder (CI's HOME may be read-only or shared).
        os.environ["JUPYTER_PATH"] = os.pathsep.join(
            [write_kernelspec(tmp)] + [p for p in os.environ.get("JUPYTER_PATH", "").split(os.pathsep) if p])
        os.environ["RIVERMETRY_NOTEBOOK_OUT"] = str(out)
        os.environ.setdefault("IPYTHONDIR", os.path.join(tmp, "ipython"))
        os.environ.setdefault("JUPYTER_RUNTIME_DIR", os.path.join(tmp, "runtime"))
        os.environ.setdefault("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # ipykernel's debugger note on frozen modules
        os.environ["MPLBACKEND"] = "Agg"  # headless; the notebook switches to %matplotlib inline
        client = NotebookClient(nb, timeout=args.timeout, kernel_name=KERNEL_NAME, allow_errors=False,
                                resources={"metadata": {"path": str(out)}})
        t0 = time.time()
        failed = None
        try:
            client.execute()
        except (CellExecutionError, CellTimeoutError) as e:
            failed = e
        except Exception as e:  # the kernel died or did not start
            failed = e
        finally:
            nbformat.write(nb, str(executed))
        seconds = time.time() - t0

    if failed is not None:
        text = re.sub(r"\x1b\[[0-9;]*m", "", str(failed))  # IPython's colours, unreadable in a CI log
        print("notebook %s FAILED after %.0f s (executed copy: %s):\n%s" % (args.notebook, seconds, executed, text),
              file=sys.stderr)
        return 1
    print("notebook %s: %d cells ran in %.0f s; executed copy: %s"
          % (args.notebook, sum(c.cell_type == "code" for c in nb.cells), seconds, executed))
    return 0


if __name__ == "__main__":
    sys.exit(main())
