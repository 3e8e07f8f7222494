"""``torch_on_threads`` sets torch's thread count for a block and always puts it back."""

import pytest
import torch

from baselines.torch_threads import torch_on_threads


@pytest.fixture
def two_threads():
    old = torch.get_num_threads()
    torch.set_num_threads(2)
    yield
    torch.set_num_threads(old)


@pytest.mark.usefixtures("two_threads")
def test_sets_the_count_inside_and_restores_it_after():
    with torch_on_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == 2


@pytest.mark.usefixtures("two_threads")
def test_restores_the_count_when_the_block_raises():
    with pytest.raises(KeyError), torch_on_threads(1):
        assert torch.get_num_threads() == 1
        raise KeyError("boom")
    assert torch.get_num_threads() == 2


@pytest.mark.usefixtures("two_threads")
def test_none_leaves_the_count_as_it_is():
    with torch_on_threads(None):
        assert torch.get_num_threads() == 2
        torch.set_num_threads(3)  # what the block does is its own business
    assert torch.get_num_threads() == 3
