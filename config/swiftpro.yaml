# Defaults of the driver nodes (ros__parameters form); pass with --ros-args --params-file.
/**:
  ros__parameters:
    port: /dev/ttyACM0        # serial device or pyserial URL of the arm
    baud: 115200              # bit/s
    mode: 0                   # end effector: 0 normal, 1 laser, 2 3D print, 3 pen
    report_rate: 20.0         # @3 position reports requested from the arm, Hz (4.x: at most 5)
    calibration_file: ""      # calibrated geometry YAML (swiftpro_calibrate fit); empty = firmware model
    reconnect_period: 1.0     # s between attempts to reopen a lost port
    max_in_flight: 2          # commands sent before their replies arrive
    speed: 6000.0             # default feed rate of moves, mm/min
    move_timeout: 60.0        # s a move may take at most (each is stopped at its own duration x1.5 + 5 s)
    approach_deg: 0.5         # with a corrected calibration: every joint ends a move coming up by this, deg
    rate: 20.0                # SwiftproState_topic and /joint_states publishing rate, Hz
    frame_prefix: ""          # before every URDF link/joint name and joint_states name (several arms: arm1_)
