"""Write the crane monitoring project into this folder (see README.md); the files are committed, so this only
needs running after a change to ``resect.measure.crane_monitoring``."""

from pathlib import Path

from resect.measure.crane_monitoring import synthesize_project

if __name__ == "__main__":
    root = synthesize_project(Path(__file__).resolve().parent)
    print(f"wrote {root}/project.json and its files")
