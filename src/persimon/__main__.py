"""``python -m persimon`` runs the command-line interface."""

from persimon.cli import entry

if __name__ == "__main__":
    entry()
