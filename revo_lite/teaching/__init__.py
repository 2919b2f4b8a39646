"""The demo and the exercise checkers."""
