"""The safe-stop text a user reads is built once (``transfer.sslc.safe_stop_message``): the in-process lab
and lab mode raise the same sentence for the same stop, with one prefix, one lab time, the limit, its value
and what to do next, and no call into the library."""

from __future__ import annotations

import re

import pytest

from conftest import MakeLab, emulated, run_trials
from rpsdt_cosim.errors import SafetyStop
from rpsdt_cosim.transfer.sslc import SAFE_STOP_ADVICE, SafetyVerdict, safe_stop_message

LIMIT = ["transfer.sslc.max_force_n=40"]


def _assert_one_sentence(text: str) -> None:
    assert text.count("SSLC") == 1 and text.count("safe stop") == 1, text
    assert len(re.findall(r"lab time \d+\.\d{4} s", text)) == 1, text
    assert re.search(r"force magnitude 4\d\.\d+ N is beyond its limit 40 N", text), text
    assert text.endswith(SAFE_STOP_ADVICE) and "reset(" not in text and "Sslc" not in text


def test_the_builder_names_time_limit_value_and_advice_once() -> None:
    verdict = SafetyVerdict(False, 12.3456, "force magnitude", 41.25, 40.0, "N")
    assert verdict.message == safe_stop_message(12.3456, "force magnitude 41.25 N is beyond its limit 40 N") == (
        "SSLC safe stop at lab time 12.3456 s: force magnitude 41.25 N is beyond its limit 40 N; " + SAFE_STOP_ADVICE)
    assert verdict.stop_message("the motion was refused before it started").startswith(
        "SSLC safe stop at lab time 12.3456 s (the motion was refused before it started): force magnitude")
    _assert_one_sentence(verdict.message)


def test_in_process_and_lab_mode_raise_the_same_text(make_lab: MakeLab) -> None:
    with pytest.raises(SafetyStop) as in_process:
        run_trials(emulated(*LIMIT))
    with pytest.raises(SafetyStop) as lab_mode:
        run_trials(make_lab(*LIMIT))
    _assert_one_sentence(str(in_process.value))
    assert str(lab_mode.value) == str(in_process.value)
