"""The schema of a model file's JSON sidecar (``models/<scenario>.{policy,safe,gp}.json``).

Written by :mod:`sumo_ipl.intention.tables` and :mod:`sumo_ipl.intention.gp`; read back through
:func:`parse_meta`, which refuses a sidecar that is not an object, lacks a key, has one of the
wrong type or out of range, or has a key no sumo-ipl writes.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ..errors import ModelError
from ..parsing import Strict, parse

Finite = Annotated[float, Field(allow_inf_nan=False)]
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Count = Annotated[int, Field(ge=0)]
Pair = Annotated[list[Finite], Field(min_length=2, max_length=2)]
Intention = Literal["aggressive", "conservative"]


class BinsMeta(Strict):
    distance_m: list[Finite]
    speed_mps: list[Finite]
    accel_mps2: list[Finite]
    history_len: Annotated[int, Field(ge=0, le=8)]


class KernelMeta(Strict):
    amplitude: Positive
    noise: Positive
    sigma_a: Positive
    sigma_d: Positive
    sigma_v: Positive


class TrainMeta(Strict):
    ks: list[Annotated[int, Field(ge=0, le=8)]]
    n_fit: Annotated[int, Field(ge=1)]
    seed: Annotated[int, Field(ge=0)]
    test_fraction: Annotated[float, Field(ge=0, lt=1)]
    prior_counts: Annotated[float, Field(ge=0, allow_inf_nan=False)]  # the GP's weight in each cell's class probabilities


class CorrelationMeta(Strict):
    """A learned driver's AR(1) correlation of its draws, as training fitted it (sumo_ipl.demos.persistence)."""

    rho: Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]
    rhos: list[Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]]
    loglik_per_decision: list[Finite]  # at each of rhos, on the held-out interactions
    n_decisions: Count
    n_interactions: Count
    method: str

    @model_validator(mode="after")
    def _one_curve(self):
        if len(self.loglik_per_decision) != len(self.rhos):
            raise ValueError(f"has {len(self.loglik_per_decision)} log-likelihoods for {len(self.rhos)} rhos")
        if self.rho not in self.rhos:
            raise ValueError(f"rho {self.rho} is not one of its rhos")
        return self


class _Meta(Strict):
    """What every sidecar holds: format, checksum, bins, and how the model was made."""

    format_version: int
    sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")]
    bins: BinsMeta | None = None
    scenario: str | None = None
    data_sha256: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")] | None = None
    sumo_ipl_version: str | None = None
    n_interactions: Count | None = None
    n_rows: Count | None = None
    synthetic: bool | None = None
    train: TrainMeta | None = None
    k: Annotated[int, Field(ge=0, le=8)] | None = None
    cell_points: dict[str, list[Finite]] | None = None
    a_H_range_mps2: dict[Intention, Pair] | None = None


class PolicyMeta(_Meta):
    format: Literal["policy_table"]
    bins: BinsMeta
    intentions: list[Intention]
    gp_file: str | None = None
    kernel: dict[Intention, KernelMeta] | None = None
    y_mean_mps2: dict[Intention, Finite] | None = None
    correlation: CorrelationMeta | None = None  # absent in a table trained before the fit: 0 (independent draws)


class SafeMeta(_Meta):
    format: Literal["safe_table"]
    bins: BinsMeta
    actions: list[str]
    alpha: Positive
    beta: Positive
    n_pairs: Count | None = None


class GPIntentionMeta(Strict):
    kernel: KernelMeta
    n_train: Count
    y_mean_mps2: Finite


class GPMeta(_Meta):
    format: Literal["gp_model"]
    k: Annotated[int, Field(ge=0, le=8)]
    intentions: dict[Intention, GPIntentionMeta]
    correlation: CorrelationMeta | None = None  # the GP driver's; absent or null: 0


SCHEMAS = {"policy_table": PolicyMeta, "safe_table": SafeMeta, "gp_model": GPMeta}


def parse_meta(meta: Any, kind: str, where: str) -> dict:
    """``meta`` checked against the schema of ``kind``; the same dict (JSON data) back."""
    if not isinstance(meta, dict):
        raise ModelError(f"{where} holds a JSON {type(meta).__name__}, not an object; retrain or restore it")
    if meta.get("format") != kind:
        raise ModelError(f"{where} describes a {meta.get('format')!r}, not a {kind!r}; check the file name")
    parse(SCHEMAS[kind], meta, where, "retrain with `sumo-ipl train` or restore models/", error=ModelError)
    return meta
