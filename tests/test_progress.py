"""Progress: a bar on a terminal, plain periodic lines elsewhere, nothing when disabled."""

import io

from resect._progress import Progress


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_terminal_gets_a_redrawn_bar():
    out = Terminal()
    bar = Progress("batch", 4, stream=out)
    for i in range(1, 5):
        bar.update(i, f"{i} done")
    bar.close()
    text = out.getvalue()
    assert text.count("\r[batch] [") == 4 and "100.0%" in text and text.endswith("\n") and text.count("\n") == 1


def test_elsewhere_plain_lines_at_most_every_interval():
    out = io.StringIO()  # not a terminal: a log file, a pipe, CI
    bar = Progress("real", 1000, stream=out, interval=3600.0)
    for i in range(1, 1001):
        bar.update(i)
    bar.close()
    lines = out.getvalue().splitlines()
    assert "\r" not in out.getvalue()
    assert lines[0].startswith("[real] 1/1000 (0.1%)") and lines[-1].startswith("[real] 1000/1000 done in ")
    assert len(lines) == 2
    out = io.StringIO()
    bar = Progress("real", 5, stream=out, interval=0.0)
    for i in range(1, 6):
        bar.update(i)
    assert len(out.getvalue().splitlines()) == 5


def test_disabled_writes_nothing():
    for out in (io.StringIO(), Terminal()):
        bar = Progress("x", 3, enabled=False, stream=out)
        bar.update(1)
        bar.close()
        assert out.getvalue() == ""
