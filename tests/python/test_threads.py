"""Stages called from two Python threads at once: both finish with the results of a call made alone, and the GIL
is released while they run (the main thread keeps running Python)."""
import filecmp
import json
import threading

import rivermetry as rm


def run_in_threads(*calls):
    results, errors = [None] * len(calls), []

    def work(i, f):
        try:
            results[i] = f()
        except BaseException as e:  # noqa: B902 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i, f)) for i, f in enumerate(calls)]
    ticks = 0
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        ticks += 1  # Python code running in the main thread while both stages work
        threads[0].join(0.01)
    for t in threads:
        t.join()
    assert not errors, errors
    return results, ticks


def test_two_stages_at_once_give_the_results_of_one(tmp, survey):
    S = survey
    # PTV and LSPIV on the fixed video at once (the true level and bed as the mask), then
    # PTV alone: the concurrent PTV's velocities are those of the lone call.
    truth = json.loads((S / "truth" / "truth.json").read_text())
    video = dict(video=S / "video_fixed.mp4", camera=S / "cameras" / "video_fixed_camera.yaml", gcps=S / "gcps.csv",
                 gcp_pixels=S / "video_fixed_gcp_observations.csv", water_level=truth["water_level_m"],
                 mesh=S / "truth" / "bed_mesh.ply")
    (p, l), ticks = run_in_threads(lambda: rm.ptv(out=tmp / "ptv_1", **video),
                                   lambda: rm.lspiv(out=tmp / "lspiv_1", **video))
    assert ticks > 50, "the main thread did not run while the stages worked (GIL held?)"
    alone = rm.ptv(out=tmp / "ptv_alone", **video)
    assert filecmp.cmp(tmp / "ptv_1" / "velocities.csv", tmp / "ptv_alone" / "velocities.csv", shallow=False)
    assert p.report["speed_m_s"] == alone.report["speed_m_s"]
    assert l.report["vectors_kept"] > 0
    # The same stage twice at once: the same outputs.
    (a, b), _ = run_in_threads(lambda: rm.ptv(out=tmp / "ptv_a", **video), lambda: rm.ptv(out=tmp / "ptv_b", **video))
    assert a.files == b.files
    for f in ("velocities.csv", "tracks_filtered.csv"):
        assert filecmp.cmp(tmp / "ptv_a" / f, tmp / "ptv_b" / f, shallow=False), f
