// csc-node: any node(s) of a trial, by name; several `--node` run in one process sharing one DDS
// participant (see runtime/node_process.hpp). csc-launch uses it for runtime.processes/process:.
#include "runtime/node_process.hpp"

int main(int argc, char** argv) { return csc::runtime::node_main(argc, argv, ""); }
