"""The action codec: what is encoded decodes to the same slot and residual, in its space."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.actions import ActionCodec


@settings(max_examples=60, deadline=None)
@given(
    mode=st.sampled_from(["select_residual", "select", "residual"]),
    top_k=st.integers(1, 16),
    k=st.integers(0, 15),
    r=st.lists(st.floats(-1, 1, width=32), min_size=6, max_size=6),
)
def test_encoded_actions_decode_to_what_was_encoded(
    mode: str, top_k: int, k: int, r: list[float]
) -> None:
    codec = ActionCodec(mode, top_k)
    k = 0 if mode == "residual" else k % top_k
    residual = None if mode == "select" else np.array(r, np.float32)
    action = codec.encode(k, residual)
    assert codec.space().contains(action)
    slot, back = codec.decode(action)
    assert slot == k
    np.testing.assert_array_equal(back, np.zeros(6) if residual is None else residual)


def test_what_a_mode_cannot_say_is_refused() -> None:
    with pytest.raises(InputError, match="no residual"):
        ActionCodec("select", 4).encode(1, np.zeros(6))
    with pytest.raises(InputError, match="top candidate"):
        ActionCodec("residual", 4).encode(2)
    with pytest.raises(InputError, match=r"shape \(10,\)"):
        ActionCodec("select_residual", 4).decode(np.zeros(9))
    with pytest.raises(InputError, match=r"\[-1, 1\]"):
        ActionCodec("residual", 4).decode(np.full(6, 1.5))
    with pytest.raises(InputError, match=r"integer in \[0, 4\)"):
        ActionCodec("select", 4).decode(4)
