"""``rpsdt-cosim animate``: a GIF of the plate and ball (drop test) and of the hose, drogue and probe (AAR)
from the logged data, with the frames asked for, which change over the run; MP4 only with ffmpeg."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rpsdt_cosim.cli import main
from rpsdt_cosim.errors import RecordingError
from rpsdt_cosim.view.animate import animate, ffmpeg_available


def _frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB"), dtype=np.int16))
        return out


@pytest.mark.parametrize("run", ["drop_run", "aar_run"])
def test_gif_has_the_frames_asked_for_and_they_change(run: str, request: pytest.FixtureRequest,
                                                      tmp_path: Path) -> None:
    run_dir: Path = request.getfixturevalue(run)
    path = animate(run_dir, tmp_path / "a.gif", frames=7, fps=10)
    frames = _frames(path)
    assert len(frames) == 7
    # Below the time/force text (the top quarter): the plate has fallen onto the ball / the probe has closed in.
    top = frames[0].shape[0] // 4
    assert np.abs(frames[0][top:] - frames[-1][top:]).sum() > 0


def test_the_command_writes_into_the_run_folder(drop_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["animate", str(drop_run), "--frames", "3"]) == 0
    assert Path(capsys.readouterr().out.strip()) == drop_run / "animation.gif"
    assert len(_frames(drop_run / "animation.gif")) == 3


@pytest.mark.skipif(ffmpeg_available(), reason="ffmpeg is installed here: MP4 is written, not refused")
def test_mp4_without_ffmpeg_is_one_clear_error(drop_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(RecordingError, match="needs ffmpeg"):
        animate(drop_run, fmt="mp4")
    assert main(["animate", str(drop_run), "--format", "mp4"]) != 0
    err = capsys.readouterr().err
    assert "needs ffmpeg" in err and "Traceback" not in err
