"""Name prefixes of a composed scene: what is the person's, the item's, a bin's."""

#: The person's bodies, joints, sites and actuators (``human/head``).
HUMAN_PREFIX = "human/"
#: The PPE item's (``ppe/strap``).
PPE_PREFIX = "ppe/"
#: The bins' bodies: the person's bin and the robot's (``bin/person``, ``bin/robot``).
BIN_PREFIX = "bin/"
PERSON_BIN = BIN_PREFIX + "person"
ROBOT_BIN = BIN_PREFIX + "robot"
