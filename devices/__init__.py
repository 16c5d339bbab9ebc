"""ALEX as devices on an MQTT broker: one process per effector (``alex-device``), sensors that publish
their readings, and the link through which a world (a simulation, the server) drives them.

Imports :mod:`alex` and paho-mqtt only: like the learner, a device knows nothing of the web or of the
world it acts in. The topic scheme is in :mod:`devices.topics`.
"""
