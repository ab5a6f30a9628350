"""The workstation: the viser server, the 3D scene, GUI panels, the teaching session (turn-taking,
interruption), the MCAP recorder and the `teachpad` command line. It joins the tablet, the learner and
the robot, which never import each other."""
