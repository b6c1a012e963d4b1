"""Decentralised deployment: one physics process and one learner process per ram, talking over UDP.

``python -m hydromj.deploy`` (:mod:`hydromj.deploy.physics`) starts the physics and the learners
(:mod:`hydromj.deploy.learner`); :mod:`hydromj.deploy.wire` is their datagram format.
"""
