// mpog-sim orders (sim/orders_cmd.cc): the modes of a game of N cars from a scenario's start.
#pragma once

namespace mpog {

// The description of `mpog-sim orders --help` (the options describe themselves).
inline constexpr const char* kOrdersUsage =
    "Solves every passing order (mode) of the scenario's game of 2 to 4 cars from its start\n"
    "(--seed S > 0: the start jittered as the study does) and prints each mode's order, status,\n"
    "validity, the order its solution realises, the closest approach, the prior and the cars'\n"
    "values; --svg writes every mode's predicted paths. Default scenario merge3. Exit 0 when\n"
    "some mode is valid, 1 when none is, 2 on a usage or scenario error.";

// argv[1] == "orders".
int main_orders(int argc, char** argv);

}  // namespace mpog
