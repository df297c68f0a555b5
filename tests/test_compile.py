"""sampeff._compile: a notice when numba really compiles (not when it loads its cache)."""

import pytest
from test_gate import TWO_QUADS

from sampeff import _compile, api
from sampeff._backend import njit
from sampeff._compile import COMPILE_SECONDS, compile_notice
from sampeff.cli import EXIT_OK, main


def _fresh_kernel():
    """A kernel numba has never seen: its first call compiles (no cache: nothing on disk)."""

    @njit(cache=False)
    def twice(x):
        return 2 * x

    return twice


def test_the_first_compilation_calls_the_notice_once():
    _compile._reset()
    said = []
    kernel, other = _fresh_kernel(), _fresh_kernel()
    with compile_notice(lambda: said.append("compiling")):
        assert kernel(21) == 42
        assert other(2) == 4  # a second compilation: still one notice
    assert said == ["compiling"]
    _compile._reset()
    with compile_notice(lambda: said.append("again")):
        assert kernel(5) == 10  # compiled already: no event
    assert said == ["compiling"]
    with compile_notice(lambda: said.append("outside")):
        pass
    _fresh_kernel()(1)  # no notice held: nothing said, and the process keeps its state
    assert said == ["compiling"]


@pytest.fixture
def compiling_score(monkeypatch):
    """score_file that compiles a fresh kernel first, as a cold numba cache would."""
    real = api.score_file

    def score_file(*args, **kwargs):
        _fresh_kernel()(1)
        return real(*args, **kwargs)

    _compile._reset()
    monkeypatch.setattr(api, "score_file", score_file)
    yield
    _compile._reset()


def test_score_says_it_compiles_on_stderr_unless_quiet(capsys, tmp_path, compiling_score):
    mesh = tmp_path / "a.obj"
    mesh.write_text(TWO_QUADS.format(left="m", right="m"))
    assert main(["score", str(mesh), "--json"]) == EXIT_OK
    out, err = capsys.readouterr()
    line = (f"sampeff: compiling kernels, once (~{COMPILE_SECONDS} s); later runs load them "
            "from numba's cache")  # fmt: skip
    assert err.splitlines().count(line) == 1 and line not in out
    _compile._reset()
    assert main(["score", str(mesh), "--json", "-q"]) == EXIT_OK
    assert "compiling" not in capsys.readouterr().err
