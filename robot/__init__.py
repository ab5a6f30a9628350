"""Darwin's body: the DARwIn-OP model (pinocchio, from robot_assets/), inverse kinematics for arms and
head, touch-gesture trajectories with gaze, and social behaviours (emotion, speech, gesture)."""
