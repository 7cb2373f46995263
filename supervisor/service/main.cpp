// cdcr-supervisor: see supervisor/service/cli.hpp and docs/services.md.
#include "supervisor/service/cli.hpp"

int main(int argc, char** argv) { return cdcr::supervisor::supervisor_main(argc, argv); }
