"""Minari writing and reading, and converters to third-party offline-RL formats."""

from pps_explore.data.digest import dataset_digest
from pps_explore.data.validate import ValidationReport, validate_dataset
from pps_explore.data.writer import Episode, dataset_exists, dataset_path, write_dataset

__all__ = [
    "Episode",
    "ValidationReport",
    "dataset_digest",
    "dataset_exists",
    "dataset_path",
    "validate_dataset",
    "write_dataset",
]
