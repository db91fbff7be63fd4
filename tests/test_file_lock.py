"""The lock around first compilations (dualmm.core.file_lock): it holds out another thread of the
process as it does another process, and it is no lock, not an error, where its file cannot be made."""

from __future__ import annotations

import threading
import time

from dualmm.core.file_lock import locked


def test_a_second_holder_waits_until_the_first_releases(tmp_path):
    path = tmp_path / "kernel.lock"
    held, release, order = threading.Event(), threading.Event(), []

    def first():
        with locked(path):
            order.append("first in")
            held.set()
            release.wait(10)
            order.append("first out")

    def second():
        held.wait(10)
        with locked(path):
            order.append("second in")

    threads = [threading.Thread(target=first), threading.Thread(target=second)]
    for thread in threads:
        thread.start()
    assert held.wait(10)
    time.sleep(0.3)  # the second thread is waiting on the lock meanwhile
    assert order == ["first in"]
    release.set()
    for thread in threads:
        thread.join(10)
    assert order == ["first in", "first out", "second in"]


def test_no_lock_and_no_error_where_the_lock_file_cannot_be_created(tmp_path):
    ran = []
    with locked(tmp_path / "no such folder" / "kernel.lock"):
        ran.append(True)
    assert ran == [True]
    assert not (tmp_path / "no such folder").exists()
