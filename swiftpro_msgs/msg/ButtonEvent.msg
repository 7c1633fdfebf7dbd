# A press of one of the two buttons on the arm's base (firmware 3.x `@4` report, after `M2213 V0`).
uint8 MENU = 0
uint8 PLAY = 1
uint8 CLICK = 1
uint8 LONG_PRESS = 2
builtin_interfaces/Time stamp  # when the driver read the report
uint8 button                   # MENU or PLAY
uint8 action                   # CLICK or LONG_PRESS
