"""ocp.parallel.progress: the tqdm bar of a long run."""
import io

from ocp.parallel.progress import Progress


def test_progress_reports_done_rate_and_time_left():
    stream = io.StringIO()
    bar = Progress(10, done=4, stream=stream, enabled=True)
    bar.update(3)
    bar.close()
    text = stream.getvalue()
    # tqdm's meter: done/total, percentage, elapsed<left, rate
    assert "7/10" in text and "70%" in text and "<" in text and "case" in text


def test_progress_is_off_when_not_a_terminal_unless_asked():
    stream = io.StringIO()  # not a TTY
    bar = Progress(10, stream=stream)
    bar.update(10)
    bar.close()
    assert stream.getvalue() == ""


def test_progress_time_left_follows_the_recent_rate():
    # a first slow case must not fix the ETA: tqdm's moving average follows the recent rate
    clock = [0.0]
    bar = Progress(1000, stream=io.StringIO(), enabled=True)
    bar.bar._time = lambda: clock[0]
    bar.bar.start_t = bar.bar.last_print_t = 0.0
    clock[0] = 60.0
    bar.update(1)  # the first case took a minute (workers starting, compiling)
    for _ in range(200):
        clock[0] += 0.01
        bar.update(1)
    d = bar.bar.format_dict
    left = (d["total"] - d["n"]) / d["rate"]
    assert left < 60, left  # the whole-run mean rate would say ~ 250 s
    bar.close()
