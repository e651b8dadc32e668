"""Shared assertions of the CLI tests."""


def assert_one_line_error(code, out, err):
    """Bad input: exit 2, nothing on stdout, exactly one line on stderr, no traceback,
    warning or usage dump."""
    assert code == 2
    assert out == ""
    assert err.endswith("\n")
    assert len(err.splitlines()) == 1, err
    for noise in ("Traceback", "Warning", "usage:"):
        assert noise not in err
