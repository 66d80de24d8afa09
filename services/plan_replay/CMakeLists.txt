# mpog-plan-replay: a stand-in plan source for tests where the game cannot run (the qemu guest).
mpog_executable(mpog-plan-replay SOURCES main.cc DEPS mpog_merge mpog_idl_convert mpog_dds mpog_service)
