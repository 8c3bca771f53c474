name: counting
episodes: 3
fail_repeat: -1
sleep_s: 0.0
die_repeat: -1
