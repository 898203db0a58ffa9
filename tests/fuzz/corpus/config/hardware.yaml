camera: {source: v4l2:0, width: 640, height: 480, fx: 800, fy: 800, cx: 320, cy: 240}
motor_board: {port: /dev/ttyUSB0, baud: 115200, check_mode: true}
