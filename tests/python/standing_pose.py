"""The standing figure the measure tests move: joint name -> (x, y, z) in metres."""

# A standing figure facing +z, its left on +x (the SMPL convention), feet at y = 0.
STAND = {
    "pelvis": (0, 0.95, 0), "left_hip": (0.09, 0.88, 0), "right_hip": (-0.09, 0.88, 0), "spine1": (0, 1.05, 0),
    "left_knee": (0.1, 0.5, 0), "right_knee": (-0.1, 0.5, 0), "spine2": (0, 1.18, 0), "left_ankle": (0.1, 0.08, 0),
    "right_ankle": (-0.1, 0.08, 0), "spine3": (0, 1.3, 0), "left_foot": (0.1, 0.02, 0.12),
    "right_foot": (-0.1, 0.02, 0.12), "neck": (0, 1.5, 0), "left_collar": (0.08, 1.45, 0),
    "right_collar": (-0.08, 1.45, 0), "head": (0, 1.65, 0), "left_shoulder": (0.18, 1.43, 0),
    "right_shoulder": (-0.18, 1.43, 0), "left_elbow": (0.2, 1.15, 0), "right_elbow": (-0.2, 1.15, 0),
    "left_wrist": (0.22, 0.9, 0), "right_wrist": (-0.22, 0.9, 0)}
