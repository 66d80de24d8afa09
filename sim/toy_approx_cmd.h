// mpog-toy's approximation studies (docs/toy.md, "How good the approximations are"):
//   mpog-toy approx  [--eps-values L] [--beta-values L] [--json] [--plot FILE.png]
//   mpog-toy merge1d [--beta-values L] [--leads L] [--horizon T] [--points N] [--half-width W]
//                    [--json] [--plot FILE.png]
// argv[0] is the subcommand's name. Exit codes: 0 ok, 1 a failed solve or plot, 2 a usage error.
#pragma once

namespace mpog {

int run_toy_approx(int argc, char** argv);
int run_toy_merge1d(int argc, char** argv);

}  // namespace mpog
