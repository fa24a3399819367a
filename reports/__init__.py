"""The analysis report builder (code and templates; generated output goes to --out)."""

from .builder import build_report

__all__ = ["build_report"]
