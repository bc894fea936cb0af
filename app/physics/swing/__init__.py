"""Virtual swing robot: flexible shaft through the downswing, then impact and flight (issue 5).

Public entry points: :func:`app.physics.swing.shot.simulate_shot`,
:func:`app.physics.swing.shot.tune_swing`, :class:`app.physics.swing.robot.RobotSwing`.
"""
