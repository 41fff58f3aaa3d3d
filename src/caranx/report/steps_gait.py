"""Reproduction steps for the gait part of the paper: Fig 3, Table 1, Table 2, firmware."""

from __future__ import annotations

from caranx.report.reproduce import Step

STEPS: list[Step] = []
