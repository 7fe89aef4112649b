"""Routers by resource: health, analytical, budgets, flywheel."""
