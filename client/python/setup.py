"""Packages deformclient with the parts the CMake build generated into BUILD/python.

The generated parts (deform/v1 stubs, deformclient/_health_pb2.py and the frame decoder
extension deformclient/_codec*.so) come from `scripts/build.sh deform_python_stubs
deform_python_ext`. BUILD is $DEFORM_BUILD_DIR, else the repository's build/ (two folders up).
setuptools' own build folders go there too, so an install writes nothing into the source tree.
"""
import glob
import os
import shutil

from setuptools import Distribution, setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))
BUILD = os.path.abspath(os.environ.get("DEFORM_BUILD_DIR") or os.path.join(HERE, "..", "..", "build"))
GENERATED = os.path.join(BUILD, "python")


def generated_files():
    """(source, destination relative to the package root) of every generated part; raises
    SystemExit naming the missing build step when one is absent."""
    files = [os.path.join("deform", "v1", "deform_pb2.py"),
             os.path.join("deform", "v1", "deform_pb2_grpc.py"),
             os.path.join("deformclient", "_health_pb2.py")]
    codec = glob.glob(os.path.join(GENERATED, "deformclient", "_codec*.so"))
    if len(codec) != 1:
        raise SystemExit(f"deformclient: expected one _codec*.so in {GENERATED}/deformclient, found "
                         f"{len(codec)}: run scripts/build.sh deform_python_stubs deform_python_ext "
                         "(or set DEFORM_BUILD_DIR)")
    files.append(os.path.relpath(codec[0], GENERATED))
    for f in files:
        if not os.path.exists(os.path.join(GENERATED, f)):
            raise SystemExit(f"deformclient: {os.path.join(GENERATED, f)} is missing: run "
                             "scripts/build.sh deform_python_stubs deform_python_ext")
    return [(os.path.join(GENERATED, f), f) for f in files]


class BuildWithGenerated(build_py):
    """build_py that also copies the generated stubs and the extension into the package."""

    def run(self):
        parts = generated_files()
        super().run()
        for source, relative in parts:
            target = os.path.join(self.build_lib, relative)
            os.makedirs(os.path.dirname(target), exist_ok=True)
            shutil.copy2(source, target)


class BinaryDistribution(Distribution):
    """The wheel holds a compiled module: tag it for this interpreter and platform."""

    def has_ext_modules(self):
        return True


os.makedirs(os.path.join(BUILD, "python-dist"), exist_ok=True)
# Metadata and the package list are in pyproject.toml; the generated deform/v1 stubs (their
# own import path, a namespace package) are copied in by BuildWithGenerated.
setup(
    cmdclass={"build_py": BuildWithGenerated},
    distclass=BinaryDistribution,
    options={"build": {"build_base": os.path.join(BUILD, "python-dist", "build")},
             "egg_info": {"egg_base": os.path.join(BUILD, "python-dist")}},
)
