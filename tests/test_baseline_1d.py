"""The 1D model's own consistency: its contacts as in the modal ROM."""

from __future__ import annotations

import numpy as np

from rom import load_scene
from rom.baseline.model1d import one_dof_parameters


def test_no_seat_means_no_seat_squeeze_film() -> None:
    # free-oscillation: no retainer and contact.seat = false, so no contact strip
    # has a film; the squeeze-film switch must change nothing (it added the seat's
    # film regardless before).
    scene = load_scene("free-oscillation")
    assert not scene.contact.seat and not scene.retainer.present
    with_film = one_dof_parameters(scene.with_changes({"contact.squeeze_film": True}))
    without = one_dof_parameters(scene.with_changes({"contact.squeeze_film": False}))
    np.testing.assert_array_equal(with_film.damping_n_s_m, without.damping_n_s_m)
    # with the seat the film is there, largest near the seat
    seated = scene.with_changes({"contact.seat": True, "contact.squeeze_film": True})
    b = one_dof_parameters(seated).damping_n_s_m
    assert b[0] > without.damping_n_s_m[0]
