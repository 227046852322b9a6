"""rivermetry.calibrate on chessboard photos rendered here through a known camera (numpy ray casting through the
bindings' Camera.unproject, 2x2 supersampled): the same camera file as `rivermetry calibrate` on the same photos,
and the true intrinsics recovered."""
import filecmp
import math
import subprocess

import numpy as np
import pytest

import rivermetry as rm
from pngs import write_png

SQUARE = 0.025           # m
COLS, ROWS = 10, 7       # squares; inner corners 9 x 6
TRUE = dict(width=640, height=480, fx=600.0, fy=600.0, cx=322.0, cy=236.0, k1=-0.12, k2=0.03)


def look_at(center, target, up=(0.0, 1.0, 0.0)):
    """cam_from_world rotation and translation of a camera at `center` looking at `target` (z forward, y down)."""
    z = np.asarray(target, float) - center
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return R, -R @ center


def render(camera, R, t, ss=2):
    """Grey image of the board (plane z = 0, squares from (0, 0)) seen by `camera` at cam_from_world (R, t)."""
    w, h = camera.width, camera.height
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    acc = np.zeros((h, w))
    C = -R.T @ t
    for du in offs:
        for dv in offs:
            px = np.column_stack([(u + du).ravel(), (v + dv).ravel()]).astype(float)
            rays = camera.unproject(px) @ R  # camera-frame rays to world: R^T d, as row vectors d^T R
            s = -C[2] / rays[:, 2]
            P = C + s[:, None] * rays
            i, j = np.floor(P[:, 0] / SQUARE), np.floor(P[:, 1] / SQUARE)
            on_board = (i >= 0) & (i < COLS) & (j >= 0) & (j < ROWS) & (s > 0)
            margin = (i >= -1) & (i <= COLS) & (j >= -1) & (j <= ROWS) & (s > 0)
            val = np.where(on_board, np.where((i + j) % 2 == 0, 30.0, 225.0), np.where(margin, 225.0, 128.0))
            acc += val.reshape(h, w)
    return acc / (ss * ss)


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    d = tmp_path_factory.mktemp("board")
    cam = rm.Camera(**TRUE)
    rng = np.random.default_rng(7)
    centre = np.array([COLS * SQUARE / 2, ROWS * SQUARE / 2, 0.0])
    for k in range(16):
        dist = rng.uniform(0.32, 0.5)
        tilt, az = math.radians(rng.uniform(5, 35)), rng.uniform(0, 2 * math.pi)
        eye = centre + dist * np.array([math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), -math.cos(tilt)])
        target = centre + np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), 0.0])
        R, t = look_at(eye, target, up=(math.cos(k), math.sin(k), 0.0))
        img = render(cam, R, t)
        img += rng.normal(0, 2.0, img.shape)
        write_png(d / ("board_%02d.png" % k), np.clip(img, 0, 255))
    return d


def test_calibrate_same_as_the_cli_and_recovers_the_camera(photos, tmp, cli):
    r = rm.calibrate(images=photos, pattern="9x6", square_size_m=SQUARE, out=tmp / "py")
    p = subprocess.run([cli, "calibrate", "--images", str(photos), "--pattern", "9x6", "--square-size-m", str(SQUARE),
                        "--out", str(tmp / "cli")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert filecmp.cmp(tmp / "py" / "camera.yaml", tmp / "cli" / "camera.yaml", shallow=False)
    assert "camera.yaml" in r.files and "calibration_report.json" in r.files
    cam = rm.Camera.read(r.path("camera.yaml"))
    assert r.report["rms_px"] < 0.3, r.report["rms_px"]
    for k in ("fx", "fy", "cx", "cy"):
        assert abs(getattr(cam, k) - TRUE[k]) / TRUE[k] < 0.01, (k, getattr(cam, k), TRUE[k])
    # The distortion field, not the correlated k1/k2 pair: at the image corner within 1 px of the truth.
    corner = np.array([[5.0, 5.0], [630.0, 470.0]])
    truth = rm.Camera(**TRUE)
    assert np.max(np.abs(cam.undistort(corner) - truth.undistort(corner))) < 1.0


def test_calibrate_bad_input(tmp):
    with pytest.raises(rm.InputError, match="exactly one of"):
        rm.calibrate(out=tmp / "o")
    with pytest.raises(rm.InputError, match="pattern '9by6' is not COLSxROWS"):
        rm.calibrate(images=tmp, pattern="9by6", out=tmp / "o")
