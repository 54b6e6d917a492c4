"""Regularized-Stokeslet hydrodynamics: pair kernels, assembly, resistance matrices, swimmer."""

from ._kernels import cross_matrix as cross_matrix
from ._kernels import dipole as dipole
from ._kernels import rotlet as rotlet
from ._kernels import stokeslet as stokeslet
