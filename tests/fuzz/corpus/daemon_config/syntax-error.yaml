rig:
  name: [unclosed
