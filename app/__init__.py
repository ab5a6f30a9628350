"""The workstation: the viser server, the 3D scene, GUI panels, the teaching session (turn-taking,
interruption), its settings and the `teachpad` command line. It joins the tablet, the learner, the robot
and the session recording (`recording/`), which never import it."""
