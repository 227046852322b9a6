"""Bad input from Python: the module's exception types with the CLI's messages, never a crash; Ctrl-C and an
exception in the progress callback stop a long call cleanly (COLMAP's child process included)."""
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import rivermetry as rm
from pngs import write_png


def test_exception_hierarchy():
    assert issubclass(rm.InputError, ValueError)
    assert issubclass(rm.ProcessingError, RuntimeError)
    assert issubclass(rm.InternalError, rm.ProcessingError)
    assert not issubclass(rm.InputError, RuntimeError)


def test_unknown_keyword_names_it_and_suggests(tmp):
    with pytest.raises(rm.InputError, match=r"rivermetry.ptv: unknown keyword argument 'min_scor'.*did you mean"):
        rm.ptv(video=tmp / "v.mp4", out=tmp / "o", min_scor=0.5)
    assert not (tmp / "o").exists()


def test_wrong_type_and_bad_choice_name_the_keyword(tmp):
    with pytest.raises(rm.InputError, match=r"keyword 'fps'"):
        rm.ptv(video=tmp / "v.mp4", out=tmp / "o", fps="fast")
    with pytest.raises(rm.InputError, match=r"matcher.*(exhaustive|sequential)"):
        rm.sfm(images=tmp, out=tmp / "o", matcher="bogus")
    with pytest.raises(rm.InputError, match=r"keyword 'video' must be a string or a path"):
        rm.ptv(video=3, out=tmp / "o")
    with pytest.raises(rm.InputError, match=r"keyword 'progress' must be a callable"):
        rm.ptv(video=tmp / "v.mp4", out=tmp / "o", progress=5)
    with pytest.raises(rm.InputError, match=r"unknown key"):
        rm.ptv(video=tmp / "v.mp4", out=tmp / "o", options={"tracker": {"no_such": 1}})


def test_missing_required_input(tmp):
    with pytest.raises(rm.InputError, match=r"the keyword 'video' is required"):
        rm.ptv(out=tmp / "o")
    with pytest.raises(rm.InputError, match=r"the keyword 'out' is required"):
        rm.discharge(profile="p.csv", tracks="t.csv")


def cli_error(cli, *args):
    p = subprocess.run([cli, *map(str, args)], capture_output=True, text=True)
    return p.returncode, p.stderr


def test_missing_file_same_message_as_the_cli(tmp, cli):
    video = tmp / "no_such_video.mp4"
    with pytest.raises(rm.InputError) as e:
        rm.ptv(video=video, out=tmp / "py", water_level=100.0)
    assert str(video) in str(e.value)
    rc, err = cli_error(cli, "ptv", "--video", video, "--out", tmp / "cli", "--water-level", "100")
    assert rc == 1 and str(e.value) in err, (str(e.value), err)
    assert not (tmp / "py").exists(), "an input error must come before any output"


def test_bad_config_file_names_file_and_line(tmp):
    cfg = tmp / "refraction.yaml"
    cfg.write_text("refraction:\n  method: multimedia\n  no_such_key: 3\n")
    with pytest.raises(rm.InputError, match=r"refraction.yaml:3.*no_such_key"):
        rm.refraction(cloud=tmp / "c.ply", out=tmp / "o", config=cfg)


def test_processing_error_when_colmap_fails(tmp, cli):
    (tmp / "photos").mkdir()
    for name in ("a.png", "b.png"):
        write_png(tmp / "photos" / name, np.add.outer(np.arange(48), 4 * np.arange(64)) % 256)
    (tmp / "gcps.csv").write_text("id,X,Y,Z\n1,0,0,0\n2,10,0,0\n3,0,10,0\n")
    (tmp / "obs.csv").write_text("image,id,x,y\na.png,1,10,10\na.png,2,40,10\nb.png,3,10,40\n")
    refs = ["--gcps", tmp / "gcps.csv", "--gcp-observations", tmp / "obs.csv"]
    kw = dict(images=tmp / "photos", out=tmp / "py", colmap_binary="/bin/false", gcps=tmp / "gcps.csv",
              gcp_observations=tmp / "obs.csv")
    with pytest.raises(rm.ProcessingError) as e:
        rm.sfm(**kw)
    rc, err = cli_error(cli, "sfm", "--images", tmp / "photos", "--out", tmp / "cli", "--colmap-binary", "/bin/false", *refs)
    assert rc == 2, err
    assert str(e.value).split(":")[0] in err
    rm.options("ptv")  # the module is still usable


def test_callback_exception_stops_the_call_and_propagates(tmp):
    calls = []

    def progress(label, done, total):
        calls.append(label)
        if len(calls) == 3:
            raise ZeroDivisionError("stop here")

    t = time.monotonic()
    with pytest.raises(ZeroDivisionError, match="stop here"):
        rm.simulate(out=tmp / "sim", preset="small", progress=progress)
    assert len(calls) == 3
    assert time.monotonic() - t < 15
    # and a next call works
    assert len(rm.options("discharge")) > 10


def interrupt_after(seconds):
    t = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
    t.start()
    return t


def test_ctrl_c_stops_a_long_call(tmp):
    timer = interrupt_after(1.5)
    t = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        rm.simulate(out=tmp / "sim", preset="small")  # ~15-25 s uninterrupted
    timer.join()
    assert time.monotonic() - t < 8, "Ctrl-C took %.1f s to stop simulate" % (time.monotonic() - t)


def colmap_children(marker):
    """Processes whose command line mentions `marker` (read from /proc: no procps needed)."""
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            with open("/proc/%s/cmdline" % pid, "rb") as f:
                cmd = f.read().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if marker in cmd:
            found.append((pid, cmd))
    return found


def test_ctrl_c_kills_colmap(tmp, survey):
    out = tmp / "sfm_interrupted"
    timer = interrupt_after(4.0)
    t = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        rm.sfm(images=survey / "photos", out=out, camera=survey / "cameras" / "survey_camera.yaml",
               gcps=survey / "gcps.csv", gcp_observations=survey / "gcp_observations.csv")
    timer.join()
    assert time.monotonic() - t < 10
    time.sleep(0.5)
    assert colmap_children(str(out)) == [], "COLMAP still runs after Ctrl-C"


STAGE_FUNCTIONS = ["sfm", "water_level", "refraction", "surface", "section", "ptv", "lspiv", "stiv", "discharge",
                   "rating", "calibrate"]


def required_inputs(fn, tmp):
    return {r["keyword"]: str(tmp / ("missing_" + r["keyword"])) for r in rm.keywords(fn)
            if r["kind"] == "input" and r["required"]}


def test_every_stage_on_missing_files_raises_an_input_error(tmp):
    for fn in STAGE_FUNCTIONS:
        kw = required_inputs(fn, tmp)
        if fn == "calibrate":
            kw["images"] = str(tmp / "missing_images")
        with pytest.raises(rm.InputError) as e:
            getattr(rm, fn)(**kw)
        # the missing file named, or the first unusable input said (sfm: no reference given; refraction: no level)
        assert len(str(e.value)) > 20, (fn, e.value)


def test_every_option_of_every_stage_rejects_a_wrong_type(tmp):
    """255 option keywords, each given an object that is no bool, number, string or list: an InputError naming it,
    before any work."""
    n = 0
    for fn in STAGE_FUNCTIONS:
        kw = required_inputs(fn, tmp)
        for r in rm.keywords(fn):
            if r["kind"] != "option":
                continue
            with pytest.raises(rm.InputError, match=r["keyword"]):
                getattr(rm, fn)(**kw, **{r["keyword"]: object()})
            n += 1
    assert n > 200
    assert not any(p.name.startswith("missing_") for p in tmp.iterdir()), "a stage wrote before checking its inputs"
