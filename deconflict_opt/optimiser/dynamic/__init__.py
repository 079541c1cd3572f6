"""The dynamic model: the manoeuvre flown with the vehicles' turn-rate limits, lags and braking laws.

:mod:`.formulation` builds the NLP of one structure (motion kinds per UAV); :mod:`.model` sets up that
NLP for an encounter and a discrete choice and reads its answers (:class:`.model.PlannedMotion`).
"""
