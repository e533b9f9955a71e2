"""Fuzzing the command line: damaged files, hostile names, signals (see README.md)."""
