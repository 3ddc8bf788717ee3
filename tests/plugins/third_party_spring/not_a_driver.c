/* A shared library that exports no csc-teleop entry symbol. */
__attribute__((visibility("default"))) int not_a_driver_answer(void) { return 42; }
