"""Package discovery for setuptools (the rest of the metadata is in pyproject.toml).

Code packages are found, never listed: every folder under ``hydromj/`` with an
``__init__.py`` ships. The data folders at the repository root (MJCF models,
rig, task and study configs) ship inside the package as ``hydromj/<folder>``.
"""

from setuptools import find_packages, setup

DATA_FOLDERS = ("assets", "rigs", "tasks", "studies")

setup(
    packages=find_packages(include=["hydromj", "hydromj.*"]) + [f"hydromj.{name}" for name in DATA_FOLDERS],
    package_dir={"hydromj": "hydromj", **{f"hydromj.{name}": name for name in DATA_FOLDERS}},
    package_data={f"hydromj.{name}": ["*.xml", "*.yaml"] for name in DATA_FOLDERS},
)
