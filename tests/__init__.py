"""gaitlab test suite (a package so helpers such as tests.newton_euler import cleanly)."""
