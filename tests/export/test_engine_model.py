"""The projection strictly inside the physical cone (sysid.export.engine_model)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sysid.export import EXPORT_MARGIN, project_inertia

from tests.helpers import random_rotation


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(-6, 0), st.integers(0, 2))
def test_projection_puts_links_inside_with_margin_and_barely_moves_them(seed, log_scale, flat):
    """Σ_c eigenvalues on the boundary (``flat`` of them zero, or just inside) end ≥ margin·tr(Σ_c), the tensor
    moves by at most 2·margin of its trace, and an interior link is returned unchanged."""
    rng = np.random.default_rng(seed)
    sigma = rng.uniform(0.0, 1.0, 3) * 10**log_scale
    sigma[:flat] = 0.0
    rot = random_rotation(rng)
    sig = rot @ np.diag(sigma) @ rot.T
    inertia = np.trace(sig) * np.eye(3) - sig
    projected = project_inertia(inertia)
    new_sigma = np.linalg.eigvalsh(0.5 * np.trace(projected) * np.eye(3) - projected)
    trace = float(np.sum(sigma))
    # 1e-3 of the margin: eigvalsh round-off on a tensor whose entries are ~trace
    assert new_sigma[0] >= EXPORT_MARGIN * trace * (1 - 1e-3)
    assert np.max(np.abs(projected - inertia)) <= 4 * EXPORT_MARGIN * trace + 1e-15 * trace
    moments = np.linalg.eigvalsh(projected)
    assert moments[0] + moments[1] - moments[2] >= EXPORT_MARGIN * np.sum(moments) * (1 - 1e-3)
    if np.min(sigma) > 2 * EXPORT_MARGIN * trace:
        assert np.array_equal(projected, 0.5 * (inertia + inertia.T))
