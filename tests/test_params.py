import jax
import jax.numpy as jnp
import pytest

import jaxflick as jf


def test_defaults_are_table_one_in_si():
    body, flag, hook, fluid = jf.CellBody(), jf.Flagellum(), jf.Hook(), jf.Fluid()
    assert float(body.a) == pytest.approx(1.6e-6)
    assert float(body.b) == pytest.approx(0.6e-6)
    assert float(flag.pitch) == pytest.approx(1.49e-6)
    assert float(flag.EI) == pytest.approx(1e-23)
    assert float(hook.length) == pytest.approx(100e-9)
    assert float(fluid.viscosity) == pytest.approx(1e-3)


@pytest.mark.parametrize(
    "cls, field, value",
    [
        (jf.CellBody, "length", -1e-6),
        (jf.CellBody, "width", 0.0),
        (jf.Flagellum, "EI", float("nan")),
        (jf.Flagellum, "pitch", float("inf")),
        (jf.Hook, "EI", -1e-26),
        (jf.Fluid, "viscosity", 0.0),
    ],
)
def test_bad_values_name_the_field_and_range(cls, field, value):
    with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field}.*must be finite and in"):
        cls(**{field: value})


def test_width_larger_than_length_rejected():
    with pytest.raises(ValueError, match="width"):
        jf.CellBody(length=1e-6, width=2e-6)


def test_parameters_are_traced_leaves_no_retrace():
    import equinox as eqx

    @eqx.debug.assert_max_traces(max_traces=1)
    def kh(hook):
        return hook.k_h(2e-18)

    f = jax.jit(kh)
    assert float(f(jf.Hook(EI=1e-25))) == pytest.approx(0.5)
    assert float(f(jf.Hook(EI=2e-25))) == pytest.approx(1.0)
    out = jax.vmap(lambda e: jf.Hook(EI=e).k_h(2e-18))(jnp.array([1e-25, 2e-25]))
    assert out.shape == (2,)


def test_motor_sign_convention_and_torque_speed_law():
    m = jf.Motor()
    assert float(m.torque) > 0  # a forward run
    assert float(m.hook_torque_x) == -float(m.torque)  # M_M along the body axis x
    assert jf.Motor(torque=-1e-18).torque < 0  # a backward run is allowed
    with pytest.raises(ValueError, match="Motor.torque"):
        jf.Motor(torque=0.0)
    with pytest.raises(ValueError, match="both"):
        jf.Motor(knee_hz=100.0)
    with pytest.raises(ValueError, match="knee_hz < zero_hz"):
        jf.Motor(knee_hz=300.0, zero_hz=200.0)
    assert jf.Motor(knee_hz=100.0, zero_hz=300.0).zero_hz == 300.0
