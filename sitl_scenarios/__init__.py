"""Encounter scenarios and the SITL tlogs recorded from them."""
