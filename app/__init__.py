"""The ALEX teaching server: worlds and their learners behind a REST API, a WebSocket and a viser UI.

The learner (:mod:`alex`) and the simulations (:mod:`sim`) know nothing of this package.
"""
