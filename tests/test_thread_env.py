"""``import tsd`` pins ``RAYON_NUM_THREADS`` in the C environment; Python's ``os.environ`` shows
it as well (it once did not: the variable was set below Python, which had read its environment
at start-up)."""

from __future__ import annotations

import os
import subprocess
import sys

SHOW = (
    "import os, tsd; "
    "print(os.environ.get('RAYON_NUM_THREADS'), os.environ.get('TSD_PINNED_RAYON_NUM_THREADS'))"
)


def run(env: dict[str, str]) -> list[str]:
    out = subprocess.run(
        [sys.executable, "-c", SHOW], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.split()


def test_the_pinned_thread_count_shows_in_os_environ() -> None:
    env = {k: v for k, v in os.environ.items() if "RAYON_NUM_THREADS" not in k}
    threads, pinned = run(env)
    assert threads.isdigit() and int(threads) >= 1, threads
    assert pinned == threads


def test_a_thread_count_the_user_set_is_left_alone() -> None:
    env = {k: v for k, v in os.environ.items() if "RAYON_NUM_THREADS" not in k}
    env["RAYON_NUM_THREADS"] = "3"
    threads, pinned = run(env)
    assert threads == "3"
    assert pinned == "None"
