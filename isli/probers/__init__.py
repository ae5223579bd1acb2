"""Probers: one pure `act` per scripted behaviour (oracles included), the learned prober, the motion
classifier, and the registry that names them all."""
