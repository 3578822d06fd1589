"""The path onto the robot's TMS320LF2407A: the controller image (docs/protocol.md)."""
