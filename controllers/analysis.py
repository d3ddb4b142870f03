"""Linear analysis of designed gains on the design model (paper §4.1, Fig. 6-7), via python-control.

- :func:`input_sensitivity`: the sensitivity function at the plant input,
  ``S(s) = (I + K (sI - A)^-1 B2)^-1`` (2 x 2, inputs M_yaw, M_roll): its
  singular values and, per input, ``|S_jj|`` (the paper's curves are labelled
  per input; both are given so the report can pick).
- :func:`steer_response`: Bode magnitude from delta_f to a_y (with its
  delta_f feed-through ``B1[0]``, Eq. 4) and to e_r = r_d - r, open loop
  (``K=None``) or closed by ``u = -K x``.

Data only; plotting belongs to the report.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from models.linear import DesignModel

DEFAULT_FREQ_HZ = np.logspace(-2, 2, 200)
"""Frequencies of the paper's Fig. 6-7 axes, 0.01 to 100 Hz."""


@dataclass(frozen=True)
class SensitivityResponse:
    """Input sensitivity over frequency.

    Attributes
    ----------
    freq_hz : numpy.ndarray
        (N,) frequencies, Hz.
    singular_values : numpy.ndarray
        (2, N) singular values of S(j w), largest first, 1 (not dB).
    per_input : numpy.ndarray
        (2, N) ``|S_jj(j w)|`` for M_yaw (row 0) and M_roll (row 1), 1.
    """

    freq_hz: np.ndarray
    singular_values: np.ndarray
    per_input: np.ndarray

    @property
    def singular_values_db(self) -> np.ndarray:
        return 20 * np.log10(self.singular_values)

    @property
    def per_input_db(self) -> np.ndarray:
        return 20 * np.log10(self.per_input)


@dataclass(frozen=True)
class SteerResponse:
    """Magnitudes from delta_f over frequency.

    Attributes
    ----------
    freq_hz : numpy.ndarray
        (N,) frequencies, Hz.
    ay : numpy.ndarray
        (N,) ``|a_y / delta_f|``, (m/s^2)/rad.
    er : numpy.ndarray
        (N,) ``|e_r / delta_f|``, (rad/s)/rad.
    """

    freq_hz: np.ndarray
    ay: np.ndarray
    er: np.ndarray

    @property
    def ay_db(self) -> np.ndarray:
        return 20 * np.log10(self.ay)

    @property
    def er_db(self) -> np.ndarray:
        return 20 * np.log10(self.er)


def _omega(freq_hz) -> np.ndarray:
    f = np.asarray(DEFAULT_FREQ_HZ if freq_hz is None else freq_hz, float)
    if f.ndim != 1 or f.size == 0 or np.any(~np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("frequencies must be a non-empty 1-D array of positive numbers (Hz)")
    return f


def input_sensitivity(model: DesignModel, K: np.ndarray, freq_hz=None) -> SensitivityResponse:
    """Sensitivity at the plant input of the loop ``u = -K x`` (Fig. 6).

    Parameters
    ----------
    model : DesignModel
    K : numpy.ndarray
        (2, 5) gain.
    freq_hz : array_like, optional
        Frequencies, Hz (default 0.01-100 Hz).
    """
    f = _omega(freq_hz)
    K = np.asarray(K, float)
    loop = control.ss(model.A, model.B2, K, np.zeros((K.shape[0], model.B2.shape[1])))
    S = control.feedback(control.ss([], [], [], np.eye(K.shape[0])), loop)
    resp = control.frequency_response(S, 2 * np.pi * f)
    H = np.moveaxis(np.asarray(resp.complex).reshape(K.shape[0], K.shape[0], f.size), -1, 0)
    sv = np.linalg.svd(H, compute_uv=False).T
    diag = np.abs(np.stack([H[:, j, j] for j in range(K.shape[0])]))
    return SensitivityResponse(f, sv, diag)


def steer_response(model: DesignModel, K: np.ndarray | None = None, freq_hz=None) -> SteerResponse:
    """Bode magnitudes delta_f -> a_y and delta_f -> e_r (Fig. 7).

    Parameters
    ----------
    model : DesignModel
    K : numpy.ndarray or None
        (2, 5) gain; None: no control.
    freq_hz : array_like, optional
        Frequencies, Hz (default 0.01-100 Hz).
    """
    f = _omega(freq_hz)
    K = np.zeros((2, 5)) if K is None else np.asarray(K, float)
    Acl = model.A - model.B2 @ K
    C = np.vstack([model.Cz[1] - model.Dz[1] @ K, model.Cz[0] - model.Dz[0] @ K])
    D = np.vstack([model.Dzw[1], model.Dzw[0]])
    resp = control.frequency_response(control.ss(Acl, model.B1, C, D), 2 * np.pi * f)
    H = np.asarray(resp.complex).reshape(2, f.size)
    return SteerResponse(f, np.abs(H[0]), np.abs(H[1]))
