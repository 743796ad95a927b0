"""Which geoms of the scene may touch which: MuJoCo's contype/conaffinity bits, in one place.

MuJoCo collides two geoms when (contype1 & conaffinity2) or (contype2 & conaffinity1). Each
group's contype is its own bit and its conaffinity the bits of the groups it touches:

============  =======  ===========  touches
group         contype  conaffinity
============  =======  ===========  ===============================================
robot         2        1            static scene, free objects, the spring plate
static scene  1        3            robot, free objects (floor, table, stand, block)
free objects  1        15           robot, static scene, each other, the spring plate, a human
spring plate  4        2            robot, free objects; never the block's walls
human         8        2            robot, free objects (a held peg); never the scene
============  =======  ===========  ===============================================

Robot-robot pairs never match, which skips self-collision at no cost. The spring plate slides
inside the hole with no gap to spare, so touching the walls would only add useless contacts.
A human body part (sim_robot.human) enters the robot's path and may stand where the table is:
only what the robot moves may touch it.
"""

from __future__ import annotations

from typing import Final

__all__ = [
    "FREE_CONAFFINITY",
    "FREE_CONTYPE",
    "HUMAN_CONAFFINITY",
    "HUMAN_CONTYPE",
    "PLATE_CONAFFINITY",
    "PLATE_CONTYPE",
    "ROBOT_CONAFFINITY",
    "ROBOT_CONTYPE",
    "STATIC_CONAFFINITY",
    "STATIC_CONTYPE",
]

ROBOT_CONTYPE: Final = 2
ROBOT_CONAFFINITY: Final = 1
STATIC_CONTYPE: Final = 1
STATIC_CONAFFINITY: Final = 3
FREE_CONTYPE: Final = 1
FREE_CONAFFINITY: Final = 15
PLATE_CONTYPE: Final = 4
PLATE_CONAFFINITY: Final = 2
HUMAN_CONTYPE: Final = 8
HUMAN_CONAFFINITY: Final = 2
