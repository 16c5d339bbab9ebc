"""The paper's two experiments: the Mountain Car and the box-collecting rover, with scripted tutors and
headless experiment runners (``python -m sim``). numpy, pymunk and :mod:`alex` only; nothing here knows
of the web."""
