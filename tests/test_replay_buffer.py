"""The replay buffer: ring overwrite, per-transition fields, sampling, saving."""

import pytest
import torch

from deepcsrl.learn.replay import ReplayBuffer


def transitions(first, n, num_actions=3):
    ids = torch.arange(first, first + n)
    return dict(state=ids, action=ids % num_actions, reward=ids.float() / 10,
                discount=torch.full((n,), 0.9), next_state=ids + 1, next_owner=ids % 2,
                next_mask=torch.ones(n, num_actions, dtype=torch.bool),
                loop=torch.arange(first, first + n) % 3 == 0,
                bound_reward=ids.float() / 20, bound_discount=torch.full((n,), 0.8),
                bound_next_state=ids + 2, bound_loop=torch.arange(first, first + n) % 5 == 0)


def test_keeps_the_newest_transitions_in_a_ring():
    buffer = ReplayBuffer(5, 3, torch.device("cpu"))
    buffer.add(**transitions(0, 3))
    assert buffer.size == 3
    buffer.add(**transitions(3, 4))  # overwrites 0 and 1
    assert buffer.size == 5
    assert sorted(buffer.storage["state"].tolist()) == [2, 3, 4, 5, 6]
    buffer.add(**transitions(100, 8))  # more than fit: only the newest 5
    assert sorted(buffer.storage["state"].tolist()) == [103, 104, 105, 106, 107]


@pytest.mark.parametrize("bounds", [False, True])
def test_samples_keep_each_transitions_fields_together(bounds):
    buffer = ReplayBuffer(100, 3, torch.device("cpu"), bounds)
    buffer.add(**transitions(0, 50))
    batch = buffer.sample(256, torch.Generator().manual_seed(0))
    assert batch.state.shape == (256,) and batch.next_mask.shape == (256, 3)
    assert torch.equal(batch.next_state, batch.state + 1)
    assert torch.allclose(batch.reward, batch.state.float() / 10)
    assert torch.equal(batch.loop, batch.state % 3 == 0)
    if not bounds:  # the bounding transitions are kept only where asked for
        assert batch.bound_loop is None and batch.bound_reward is None
        return
    assert torch.equal(batch.bound_loop, batch.state % 5 == 0)
    assert torch.equal(batch.bound_next_state, batch.state + 2)
    assert torch.allclose(batch.bound_reward, batch.state.float() / 20)
    assert torch.allclose(batch.bound_discount, torch.full((256,), 0.8))
    assert int(batch.state.max()) < 50


def test_round_trips_through_its_state_dict():
    buffer = ReplayBuffer(10, 3, torch.device("cpu"))
    buffer.add(**transitions(0, 13))
    copy = ReplayBuffer(10, 3, torch.device("cpu"))
    copy.load_state_dict(buffer.state_dict())
    assert copy.size == buffer.size and copy.position == buffer.position
    for name in buffer.fields:
        assert torch.equal(copy.storage[name], buffer.storage[name])


def test_rows_saved_with_other_fields_are_refused():
    with_bounds = ReplayBuffer(10, 3, torch.device("cpu"), bounds=True)
    with_bounds.add(**transitions(0, 4))
    with pytest.raises(ValueError, match="repeat_returns"):
        ReplayBuffer(10, 3, torch.device("cpu")).load_state_dict(with_bounds.state_dict())


def test_empty_buffer_and_bad_capacity():
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, 3, torch.device("cpu"))
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, 3, torch.device("cpu")).sample(2, torch.Generator())
