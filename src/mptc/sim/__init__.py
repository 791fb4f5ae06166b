"""Simulators: Pinocchio forward dynamics (fixed base) and the event set they share."""
