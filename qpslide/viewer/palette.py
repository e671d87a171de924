"""How the viewer draws: colours (RGB, 0-255), arrow time, normal length, point size."""

#: Velocity arrows are drawn as the displacement in this time [s].
ARROW_SECONDS = 2.0
#: Length [m] of the drawn unit normals.
NORMAL_LENGTH = 0.12

ROBOT_CAPSULE = (90, 140, 230)
OBSTACLE = (170, 170, 180)
ZONE = (150, 170, 200)
UNPROTECTED = (35, 35, 35)
WAYPOINT = (40, 170, 60)
ACTIVE = (245, 120, 30)
USER = (31, 119, 180)
SLIDING = (44, 160, 44)
NORMAL = (214, 39, 40)
ROW = (120, 20, 20)
CLOUD = (20, 150, 160)
MOTION = (120, 40, 200)
#: Drawn size of a measured point, as a fraction of the cloud's resolution.
POINT_SIZE = 0.3
