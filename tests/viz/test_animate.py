"""Headless animation: frame count, pixels that move with the vehicle, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from quadmanip.cli import main
from quadmanip.errors import InputError
from quadmanip.logs import load_run
from quadmanip.viz import BODY_RGB, AnimationOptions, Animator, animate_run, frame_times

iio = pytest.importorskip("imageio.v2")
pytest.importorskip("imageio_ffmpeg")

SMALL = dict(width=320, height=240)


def body_centroid(img: np.ndarray, legend: tuple[float, float, float, float]) -> np.ndarray:
    """Centroid (x, y) in pixels of the body's colour, outside the legend's box."""
    d = np.abs(img[..., :3].astype(int) - np.array(BODY_RGB)).sum(axis=-1)
    x0, y0, x1, y1 = (int(round(v)) for v in legend)
    d[max(y0 - 1, 0):y1 + 2, max(x0 - 1, 0):x1 + 2] = 999
    ys, xs = np.nonzero(d < 60)
    assert len(xs) > 10, "body colour not drawn"
    return np.array([xs.mean(), ys.mean()])


def test_frame_times_cover_the_clip(run_dir):
    run = load_run(run_dir)
    t = frame_times(run, AnimationOptions(fps=10, speed=2.0, start=0.4))
    np.testing.assert_allclose(t, 0.4 + 0.2 * np.arange(9))  # 0.4 .. 2.0 s


def test_mp4_has_expected_frame_count(run_dir, tmp_path):
    run = load_run(run_dir)
    opt = AnimationOptions(fps=10, speed=1.0, **SMALL)
    info = animate_run(run, tmp_path / "flight.mp4", opt)
    assert info.frames == 21  # 0 .. 2.0 s at 10 fps
    reader = iio.get_reader(tmp_path / "flight.mp4", format="FFMPEG")
    assert reader.count_frames() == 21
    first = reader.get_data(0)
    assert first.shape == (240, 320, 3)
    reader.close()
    assert not list(tmp_path.glob(".*part*"))


def test_gif(run_dir, tmp_path):
    assert main(["animate", str(run_dir), "-o", str(tmp_path / "f.gif"), "--fps", "5",
                 "--width", "160", "--height", "128"]) == 0
    frames = iio.mimread(tmp_path / "f.gif")
    assert len(frames) == 11


def test_body_pixels_move_as_xyz_do(run_dir, tmp_path):
    """Two --frame PNGs: the body's colour centroid sits where X, Y, Z project and moves
    between the frames by the projected displacement (a frozen or blank frame fails)."""
    run = load_run(run_dir)
    pngs = []
    for t in (0.2, 1.8):
        out = tmp_path / f"f{t}.png"
        assert main(["animate", str(run_dir), "--frame", str(t), "-o", str(out),
                     "--width", "320", "--height", "240"]) == 0
        pngs.append((iio.imread(out)[..., :3], run.index_at(t)))
    anim = Animator(run, AnimationOptions(**SMALL))  # same fixed view as the CLI's
    try:
        anim.draw(0)
        expected = [anim.project(run.q()[k, :3])[0] for _, k in pngs]
        legend = anim.legend_box()
    finally:
        anim.close()
    seen = [body_centroid(img, legend) for img, _ in pngs]
    for s, e in zip(seen, expected, strict=True):
        assert np.linalg.norm(s - e) < 4.0, (s, e)
    moved = seen[1] - seen[0]
    assert np.linalg.norm(moved) > 20
    np.testing.assert_allclose(moved, expected[1] - expected[0], atol=5.0)


def test_follow_keeps_body_centred(run_dir):
    run = load_run(run_dir)
    anim = Animator(run, AnimationOptions(follow=True, **SMALL))
    try:
        img_a = anim.draw(2)
        a = body_centroid(img_a, anim.legend_box())
        b = body_centroid(anim.draw(38), anim.legend_box())
    finally:
        anim.close()
    assert np.linalg.norm(a - b) < 6.0  # the view moved with it


@pytest.mark.parametrize(("args", "msg"), [
    (["-o", "{tmp}/f.avi"], "suffix"),
    (["--fps", "0"], "--fps"),
    (["--frame", "99", "-o", "{tmp}/f.png"], "--frame"),
    (["--frame", "1", "-o", "{tmp}/f.mp4"], ".png"),
    (["-o", "{tmp}/missing/f.mp4"], "does not exist"),
])
def test_animate_bad_input(args, msg, run_dir, tmp_path, capsys):
    rc = main(["animate", str(run_dir)] + [a.format(tmp=tmp_path) for a in args])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and msg in err and "\n" not in err, err


def test_animate_run_dir_without_csv(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["animate", str(tmp_path / "empty"), "-o", str(tmp_path / "f.mp4")]) == 2
    assert "no timeseries.csv" in capsys.readouterr().err


def test_options_validated():
    with pytest.raises(InputError, match="--speed"):
        AnimationOptions(speed=-1).validated()
