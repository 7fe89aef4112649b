"""Routers by resource: health, analytical, budgets, flywheel, sizing, control, jobs, fe."""
