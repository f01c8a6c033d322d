"""Alerting: turns model predictions into graded alerts an operator can trust."""
