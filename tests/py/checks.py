"""The Python tests' one way to report: each check prints `ok`/`FAIL` with what it checked and
collects the failures, so a test runs every check and exits non-zero once at the end."""

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def exit_status():
    """Prints how many checks failed and returns the test's exit status (0: all passed)."""
    print(f"{len(failures)} failure(s)" if failures else "all ok")
    return 1 if failures else 0
