"""Test configuration: float64 everywhere (jaxflick also switches it on at import)."""

import jax

jax.config.update("jax_enable_x64", True)
