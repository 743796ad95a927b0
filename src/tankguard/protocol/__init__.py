"""What crosses the wire: message definitions, codec, key expressions, interface facts.

Only ``tankguard.protocol.transport`` touches zenoh; everything else here is plain Python that
the robot side and the controller side may both import.
"""

__all__: list[str] = []
