"""Validation tier: the headline k_H* of the Table I swimmer (regularized Stokeslets, our
linear hook) against references computed here, never against the paper's number.

- default resolution (body 800 points, flagellum 7 per ring) vs a finer mesh (body 1600,
  flagellum 9 per ring): within 1.5%;
- the quick mode's coarse mesh (`reproduce.stability.QUICK_RESOLUTION`) vs the default: within
  3% (the promise that quick mode is the same model, coarser).
"""

from __future__ import annotations

import pytest

import jaxflick as jf
from jaxflick import stability as st
from jaxflick import swim
from jaxflick.reproduce.stability import QUICK_RESOLUTION

pytestmark = pytest.mark.validation


def _kh_star(**resolution) -> float:
    sw = swim.Swimmer.from_params(jf.CellBody(), jf.Flagellum(), jf.Fluid(), **resolution)
    return float(st.critical_kh(sw).k_h)


@pytest.fixture(scope="module")
def k_default():
    return _kh_star()


def test_kh_star_converged_in_the_mesh(k_default):
    k_fine = _kh_star(body_kwargs={"n": 1600}, flagellum_kwargs={"n_per_ring": 9})
    print(f"k_H*: default {k_default:.5f}, finer mesh {k_fine:.5f}")
    assert abs(k_default - k_fine) < 0.015 * k_fine


def test_quick_mode_kh_star_is_the_default_model_coarser(k_default):
    k_quick = _kh_star(**QUICK_RESOLUTION)
    print(f"k_H*: default {k_default:.5f}, quick {k_quick:.5f}")
    assert abs(k_quick - k_default) < 0.03 * k_default
