# mpog-plan-replay: a stand-in plan source for tests where the game cannot run (the qemu guest).
mpog_executable(mpog-plan-replay SOURCES main.cc DEPS mpog_service_messages mpog_dds)
