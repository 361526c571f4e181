#include "peendem/peendem.hpp"
int main() { return 0; }
