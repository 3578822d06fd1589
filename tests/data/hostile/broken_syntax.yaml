name: x
robot: [unclosed
