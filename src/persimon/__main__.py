"""``python -m persimon`` runs the command-line interface."""

from persimon.cli import main

if __name__ == "__main__":
    main()
