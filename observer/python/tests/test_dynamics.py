"""aerobat.Model against `aerobat dynamics`, batches against single states, and every error path."""

import json
import threading
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import numpy.typing as npt
import pytest

import aerobat
from conftest import REPO, run

Array = npt.NDArray[np.float64]
State = tuple[Array, ...]


def random_rotation(rng: np.random.Generator) -> Array:
    """A random rotation from a unit quaternion."""
    w, x, y, z = rng.normal(size=4) / 1.0
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def states(model: aerobat.Model, n: int, seed: int = 0) -> State:
    """n random states as batched arrays: (R, p, theta, v) or (theta, v)."""
    rng = np.random.default_rng(seed)
    theta = rng.uniform(-1.5, 1.5, size=(n, model.nj))
    v = rng.uniform(-5.0, 5.0, size=(n, model.nv))
    if not model.floating:
        return theta, v
    rotation = np.stack([random_rotation(rng) for _ in range(n)])
    position = rng.uniform(-1.0, 1.0, size=(n, 3))
    return rotation, position, theta, v


def single(batch: State, i: int) -> State:
    """State i of a batch, as its own contiguous arrays."""
    return tuple(np.ascontiguousarray(a[i]) for a in batch)


def no_velocity(state: State) -> State:
    """The configuration part of a state (drops v)."""
    return state[:-1]


@pytest.mark.parametrize("name", aerobat.models())
def test_matches_the_cli_dynamics_command(cli: Path, name: str) -> None:
    model = aerobat.Model(name)
    batch = states(model, 12, seed=1)
    lines = []
    for i in range(12):
        s = single(batch, i)
        line: dict[str, list[float]] = {"theta": s[-2].tolist(), "v": s[-1].tolist()}
        if model.floating:
            line["R"] = s[0].reshape(9).tolist()
            line["p"] = s[1].tolist()
        lines.append(json.dumps(line))
    done = run(cli, "dynamics", "--model", name, stdin="\n".join(lines) + "\n")
    assert done.returncode == 0, done.stderr
    out = [json.loads(text) for text in done.stdout.splitlines()]
    assert len(out) == 12
    for i, expected in enumerate(out):
        s = single(batch, i)
        m_cli, c_cli, g_cli = (np.array(expected[k]) for k in ("M", "C", "G"))
        # The CLI runs the separate compiled functions: the same code, so the same bits.
        assert np.array_equal(model.mass_matrix(*no_velocity(s)), m_cli)
        assert np.array_equal(model.coriolis_matrix(*s), c_cli)
        assert np.array_equal(model.gravity(*no_velocity(s)), g_cli)
        # The fused pass is other code: it agrees to rounding.
        m, c, g = model.mass_coriolis_gravity(*s)
        for ours, theirs in ((m, m_cli), (c, c_cli), (g, g_cli)):
            scale = max(1.0, float(np.abs(theirs).max()))
            assert float(np.abs(ours - theirs).max()) <= 1e-15 * scale


@pytest.mark.parametrize("name", aerobat.models())
def test_batches_equal_single_states_and_the_vectors_are_consistent(name: str) -> None:
    model = aerobat.Model(name)
    batch = states(model, 7, seed=2)
    functions: list[tuple[Callable[..., Array], bool]] = [
        (model.mass_matrix, False),
        (model.coriolis_matrix, True),
        (model.gravity, False),
        (model.bias, True),
        (model.momentum, True),
        (model.observer_vector, True),
    ]
    for f, with_v in functions:
        args = batch if with_v else no_velocity(batch)
        out = f(*args)
        assert out.dtype == np.float64 and out.shape[0] == 7 and out.flags.c_contiguous
        for i in range(7):
            one = f(*single(args, i))
            assert one.shape == out.shape[1:]
            assert out[i].tobytes() == one.tobytes()
    m, c, g = model.mass_coriolis_gravity(*batch)
    assert m.shape == (7, model.nv, model.nv) and g.shape == (7, model.nv)
    for i in range(7):
        mi, ci, gi = model.mass_coriolis_gravity(*single(batch, i))
        assert (m[i].tobytes(), c[i].tobytes(), g[i].tobytes()) == (mi.tobytes(), ci.tobytes(), gi.tobytes())
    v = batch[-1]
    close: Callable[[Array, Array], bool] = lambda a, b: bool(np.allclose(a, b, rtol=1e-12, atol=1e-12))
    assert close(model.momentum(*batch), np.einsum("nij,nj->ni", m, v))
    assert close(model.observer_vector(*batch), np.einsum("nji,nj->ni", c, v) - g)
    assert close(model.bias(*batch), np.einsum("nij,nj->ni", c, v) + g)
    # M symmetric positive definite.
    assert np.array_equal(m, np.transpose(m, (0, 2, 1)))
    assert all(np.linalg.eigvalsh(mi).min() > 0 for mi in m)


def test_model_attributes_and_unknown_names() -> None:
    # Every model file in models/ is compiled, in file-name order (read here independently).
    files = sorted((REPO / "models").glob("*.json"))
    assert aerobat.models() == [json.loads(f.read_text())["name"] for f in files]
    assert {"aerobat", "chain12", "double_pendulum", "rigid_body"} <= set(aerobat.models())
    m = aerobat.Model("aerobat")
    assert (m.name, m.nv, m.nj, m.floating) == ("aerobat", 14, 8, True)
    assert m.coordinates == ["p_L", "m_L", "e_L", "f_L", "p_R", "m_R", "e_R", "f_R"]
    d = aerobat.Model("double_pendulum")
    assert (d.nv, d.nj, d.floating, d.coordinates) == (2, 2, False, ["q1", "q2"])
    with pytest.raises(ValueError, match=r"unknown built-in model 'nope'; available: aerobat, chain12"):
        aerobat.Model("nope")
    for obj in (aerobat, aerobat.Model, aerobat.Model.mass_coriolis_gravity, aerobat.observe,
                aerobat.read_log, aerobat.Regressor, aerobat.Regressor.predict):
        assert obj.__doc__


def test_empty_batches_and_a_model_without_joints() -> None:
    m = aerobat.Model("aerobat")
    mm, cc, gg = m.mass_coriolis_gravity(np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 8)), np.zeros((0, 14)))
    assert (mm.shape, cc.shape, gg.shape) == ((0, 14, 14), (0, 14, 14), (0, 14))
    rb = aerobat.Model("rigid_body")
    assert (rb.nj, rb.nv) == (0, 6)
    g = rb.gravity(np.eye(3), np.zeros(3), np.zeros(0))
    assert g.shape == (6,) and g[5] > 0  # the world-z row: m g


def good_state() -> State:
    theta = np.linspace(-0.5, 0.5, 8)
    return np.eye(3), np.zeros(3), theta, np.linspace(-1.0, 1.0, 14)


def error(f: Callable[..., object], *args: object) -> str:
    with pytest.raises(ValueError) as info:
        f(*args)
    return str(info.value)


def test_error_paths_of_one_state() -> None:
    m = aerobat.Model("aerobat")
    R, p, th, v = good_state()
    f = m.mass_coriolis_gravity
    # Shapes: the CLI's messages.
    assert error(f, R, p, th[:7], v) == "field 'theta': expected 8 numbers, got 7"
    assert error(f, R, p, th, v[:13]) == "field 'v': expected 14 numbers, got 13"
    assert error(f, R, np.zeros(4), th, v) == "field 'p': expected 3 numbers, got 4"
    assert error(f, R.reshape(9), p, th, v) == "field 'R': expected shape (3, 3) (one state) or (N, 3, 3) (a batch), got (9,)"
    assert error(f, R, p, th.reshape(2, 4), v) == "field 'theta': expected shape (8,) (one state, as R is), got (2, 4)"
    assert error(f, np.array(1.0), p, th, v).startswith("field 'R': expected shape (3, 3)")
    assert error(f, p, th, v) == "mass_coriolis_gravity() of floating-base model 'aerobat' takes (R, p, theta, v), got 3 arrays"
    assert error(f, th, v) == "field 'R': missing (floating-base model needs R, p, theta, v)"
    assert error(m.mass_matrix, th) == "field 'R': missing (floating-base model needs R, p, theta)"
    assert error(m.mass_matrix, R, p, th, v) == "mass_matrix() of floating-base model 'aerobat' takes (R, p, theta), got 4 arrays"
    # Dtypes and types.
    assert error(f, R, p, th.astype(np.float32), v) == "field 'theta': expected dtype float64, got float32 (convert with .astype(numpy.float64))"
    assert error(f, R, p, np.arange(8), v).startswith("field 'theta': expected dtype float64, got int64")
    assert error(f, R, p, th, v.astype(">f8")) == "field 'v': expected dtype float64, got >f8 (convert with .astype(numpy.float64))"
    assert error(f, R, p, th, v.tolist()) == "field 'v': expected a numpy float64 array, got list"
    assert error(f, R, p, th, None) == "field 'v': expected a numpy float64 array, got NoneType"
    # Layout.
    assert error(f, np.asfortranarray(R + np.tri(3) * 0), p, th, v) == "field 'R': array is not C-contiguous (pass numpy.ascontiguousarray(R))"
    assert error(f, R, p, np.linspace(0, 1, 16)[::2], v) == "field 'theta': array is not C-contiguous (pass numpy.ascontiguousarray(theta))"
    raw = np.zeros(14 * 8 + 1, dtype=np.uint8)[1:].view(np.float64)
    assert not raw.flags.aligned
    assert error(f, R, p, th, raw) == "field 'v': array is not aligned (pass a copy: v.copy())"
    # Values.
    bad_v = v.copy()
    bad_v[3] = np.nan
    assert error(f, R, p, th, bad_v) == "field 'v': entry 3 is not finite (NaN)"
    bad_r = R.copy()
    bad_r[1, 2] = -np.inf
    assert error(f, bad_r, p, th, v) == "field 'R': entry (1, 2) is not finite (-inf)"
    bad_p = p.copy()
    bad_p[0] = np.inf
    assert error(f, R, bad_p, th, v) == "field 'p': entry 0 is not finite (inf)"
    msg = error(f, 2 * R, p, th, v)
    assert msg.startswith("field 'R': not a rotation matrix (max |RᵀR − I| = 3e0, det = 8; tolerance 1e-6)")
    reflection = np.diag([1.0, 1.0, -1.0])
    assert "det = -1" in error(f, reflection, p, th, v)


def test_rotation_tolerance_is_the_clis(cli: Path) -> None:
    m = aerobat.Model("aerobat")
    _, p, th, v = good_state()
    for scale, accepted in ((1 + 4e-7, True), (1 + 2e-6, False)):
        R = np.eye(3) * np.array([scale, 1.0, 1.0])
        line = json.dumps({"R": R.reshape(9).tolist(), "p": p.tolist(), "theta": th.tolist(), "v": v.tolist()})
        done = run(cli, "dynamics", "--model", "aerobat", stdin=line + "\n")
        assert (done.returncode == 0) == accepted, done.stderr
        if accepted:
            m.gravity(R, p, th)
        else:
            ours = error(m.gravity, R, p, th)
            assert f"stdin line 1: {ours}" in done.stderr


def test_error_paths_of_batches_and_fixed_bases() -> None:
    m = aerobat.Model("aerobat")
    R, p, th, v = states(m, 5, seed=3)
    f = m.mass_coriolis_gravity
    assert error(f, R, p, th, v[:4]) == "field 'v': expected shape (5, 14) (a batch of 5 states, as R is), got (4, 14)"
    assert error(f, R, p, th[0], v) == "field 'theta': expected shape (5, 8) (a batch of 5 states, as R is), got (8,)"
    bad = R.copy()
    bad[3] *= 1.01
    assert error(f, bad, p, th, v).startswith("state 3: field 'R': not a rotation matrix")
    bad_v = v.copy()
    bad_v[4, 13] = np.nan
    assert error(f, R, p, th, bad_v) == "state 4: field 'v': entry 13 is not finite (NaN)"
    assert error(f, R, p, th, np.asfortranarray(v)) == "field 'v': array is not C-contiguous (pass numpy.ascontiguousarray(v))"
    d = aerobat.Model("double_pendulum")
    th2, v2 = states(d, 3)
    assert error(d.bias, np.eye(3), np.zeros(3), th2[0], v2[0]) == "fields 'R'/'p' given for a fixed-base model (it takes theta and v only)"
    assert error(d.gravity, np.eye(3), np.zeros(3), th2[0]) == "fields 'R'/'p' given for a fixed-base model (it takes theta only)"
    assert error(d.bias, th2, v2[:2]) == "field 'v': expected shape (3, 2) (a batch of 3 states, as theta is), got (2, 2)"
    assert error(d.bias, th2.reshape(1, 3, 2), v2) == "field 'theta': expected shape (2,) (one state) or (N, 2) (a batch), got (1, 3, 2)"
    assert d.bias(th2, v2).shape == (3, 2)


def test_batched_calls_release_the_gil() -> None:
    m = aerobat.Model("aerobat")
    batch = states(m, 1, seed=4)
    n = 100_000
    big = tuple(np.ascontiguousarray(np.repeat(a, n, axis=0)) for a in batch)
    span: list[float] = []
    done = threading.Event()

    def work() -> None:
        span.append(time.perf_counter())
        m.mass_coriolis_gravity(*big)
        span.append(time.perf_counter())
        done.set()

    ticks: list[float] = []
    worker = threading.Thread(target=work)
    worker.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
    worker.join()
    start, end = span
    inside = [start] + [t for t in ticks if start < t < end] + [end]
    gap = max(b - a for a, b in zip(inside, inside[1:]))
    # With the GIL held for the call, this thread could not run during it: one gap as long
    # as the call. Released, it keeps ticking through the call.
    assert gap < 0.5 * (end - start), (gap, end - start)


def test_out_arrays_receive_the_results() -> None:
    m = aerobat.Model("aerobat")
    batch = states(m, 6, seed=5)
    expected = m.mass_coriolis_gravity(*batch)
    out = (np.full((6, 14, 14), np.nan), np.full((6, 14, 14), np.nan), np.full((6, 14), np.nan))
    got = m.mass_coriolis_gravity(*batch, out=out)
    assert got is out
    for a, b in zip(out, expected):
        assert a.tobytes() == b.tobytes()
    g = np.empty((6, 14))
    assert m.gravity(*batch[:3], out=g) is g and g.tobytes() == m.gravity(*batch[:3]).tobytes()
    one = single(batch, 2)
    b1 = np.empty(14)
    assert m.bias(*one, out=b1) is b1 and b1.tobytes() == m.bias(*one).tobytes()
    # Errors: shape, dtype, layout, read-only, aliasing an input, the tuple.
    assert error(lambda: m.gravity(*batch[:3], out=np.empty((5, 14)))) == "out: expected shape (6, 14), got (5, 14)"
    assert error(lambda: m.bias(*one, out=np.empty(14, dtype=np.float32))).startswith("field 'out': expected dtype float64")
    assert error(lambda: m.bias(*one, out=np.empty((14, 2))[:, 0])).startswith("field 'out': array is not C-contiguous")
    frozen = np.empty(14)
    frozen.flags.writeable = False
    assert error(lambda: m.bias(*one, out=frozen)).startswith("out: ")
    v = one[3].copy()
    assert error(lambda: m.momentum(one[0], one[1], one[2], v, out=v)).startswith("out: ")
    assert np.array_equal(v, one[3])
    not_a_tuple: Any = out[0]
    assert error(lambda: m.mass_coriolis_gravity(*batch, out=not_a_tuple)) == "out: expected a tuple of 3 arrays, got ndarray"
    assert error(lambda: m.mass_coriolis_gravity(*batch, out=(out[0], out[0], out[2]))).startswith("out[1]: ")
    assert error(lambda: m.mass_coriolis_gravity(*batch, out=(out[0], out[1], np.empty(14)))) == "out[2]: expected shape (6, 14), got (14,)"
    # A bad state leaves out as it was.
    g2 = np.zeros((6, 14))
    assert error(lambda: m.gravity(*batch[:2], np.full((6, 8), np.inf), out=g2)).startswith("state 0: field 'theta'")
    assert not g2.any()
