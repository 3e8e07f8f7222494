"""Dataset ids: the check agrees with Minari's own parser and its hints are valid ids."""

from __future__ import annotations

import re

import pytest
from minari.dataset.minari_dataset import parse_dataset_id

from pps_explore.data.writer import validate_dataset_id


def _minari_accepts(dataset_id: str) -> bool:
    try:
        namespace, name, version = parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # TypeError: Minari's answer to a missing version
        return False
    return isinstance(version, int)


@pytest.mark.parametrize(
    "dataset_id",
    ["x-v0", "ns/x-v12", "pps/acrobot-cont/aqr-rrt-v0", "NS/x_y-v3", "ab/cd/ef-v0"],
)
def test_ids_minari_accepts_pass(dataset_id: str) -> None:
    assert _minari_accepts(dataset_id)
    validate_dataset_id(dataset_id)


@pytest.mark.parametrize(
    ("dataset_id", "suggestion"),
    [
        ("bad", "bad-v0"),
        ("pps/acrobot-cont/aqr-rrt", "pps/acrobot-cont/aqr-rrt-v0"),
        ("ns/x-v", "ns/x-v0"),
        ("ns/x-vx", "ns/x-v0"),
        ("ns/x-v1.5", "ns/x-v0"),
        ("ns/x-v-1", "ns/x-v0"),
    ],
)
def test_a_missing_version_gets_a_valid_suggestion(dataset_id: str, suggestion: str) -> None:
    """Minari raises a bare ``TypeError`` for ``bad``; the check says what is missing."""
    with pytest.raises(ValueError, match="needs a version suffix") as caught:
        validate_dataset_id(dataset_id)
    message = str(caught.value)
    assert "\n" not in message
    assert message.endswith(f"e.g. {suggestion}")
    assert _minari_accepts(suggestion)
    validate_dataset_id(suggestion)


@pytest.mark.parametrize(
    ("dataset_id", "reason"),
    [
        ("n/run-v0", "namespace of at least 2 characters"),
        ("no version", "use (namespace/)name-v<version>"),
        ("ns/x.y-v0", "use (namespace/)name-v<version>"),
        ("ns//x-v0", "use (namespace/)name-v<version>"),
        ("ns/x-v0/", "use (namespace/)name-v<version>"),
        ("/x-v0", "use (namespace/)name-v<version>"),
        ("-v0", "use (namespace/)name-v<version>"),
        ("", "use (namespace/)name-v<version>"),
    ],
)
def test_other_bad_ids_say_the_form(dataset_id: str, reason: str) -> None:
    assert not _minari_accepts(dataset_id)
    with pytest.raises(ValueError, match=re.escape(reason)):
        validate_dataset_id(dataset_id)


@pytest.mark.parametrize("dataset_id", [None, 5, b"ns/x-v0", ["ns/x-v0"]])
def test_a_non_string_id_is_a_type_error(dataset_id) -> None:
    with pytest.raises(TypeError, match="a dataset id is a str"):
        validate_dataset_id(dataset_id)
