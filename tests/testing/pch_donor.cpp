// The executable whose precompiled header every test executable reuses (see
// tests/testing/CMakeLists.txt); it is built, never run.
int main() { return 0; }
