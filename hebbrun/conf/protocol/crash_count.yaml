# Episodes until a crash-free episode (MSc 5-2, Figs. 5-2 and 5-3)
# Every key, its meaning and its default: the schema in the module above (CrashCountConfig);
# this file only selects it.
defaults:
  - crash_count_schema
  - _self_
name: crash_count
