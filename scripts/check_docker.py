#!/usr/bin/env python3
"""Checks docker/Dockerfile against the binaries it ships, without Docker (this machine has no
engine): every file the runtime stage copies from the build stage exists in the build tree, and
every shared library those binaries load (`readelf -d` NEEDED, resolved by `ldd`) belongs to a
Debian package the runtime stage installs, or to one they depend on, or to the base image
(apt and what it depends on).

    scripts/check_docker.py [BUILD_DIR]     (default: build)

Exit 0 when the image would have everything; 1 with the missing packages or files named.
"""
import pathlib
import re
import shlex
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCKERFILE = ROOT / "docker" / "Dockerfile"


def stages(text):
    """The Dockerfile's instructions (continuation lines joined), split by FROM."""
    joined = re.sub(r"\\\n", " ", text)
    out = []
    for line in joined.splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        if line.upper().startswith("FROM "):
            out.append([])
        if out:
            out[-1].append(line)
    return out


def runtime_packages(stage):
    pkgs = []
    for line in stage:
        if not line.upper().startswith("RUN "):
            continue
        for cmd in re.split(r"&&|;", line[4:]):
            words = shlex.split(cmd.split(">")[0])
            if "install" in words and "apt-get" in words:
                pkgs += [w for w in words[words.index("install") + 1:] if not w.startswith("-")]
    return pkgs


def copied_files(stage, build_dir):
    """Sources of `COPY --from=build` (paths under /src/build map to build_dir)."""
    files = []
    for line in stage:
        words = shlex.split(line)
        if words[0].upper() != "COPY" or not any(w.startswith("--from=") for w in words):
            continue
        sources = [w for w in words[1:] if not w.startswith("--")][:-1]
        for s in sources:
            files.append(pathlib.Path(str(s).replace("/src/build", str(build_dir), 1)))
    return files


def package_of(path):
    real = str(pathlib.Path(path).resolve())
    for candidate in (path, real):
        r = subprocess.run(["dpkg", "-S", candidate], capture_output=True, text=True)
        if r.returncode == 0:
            return r.stdout.split(":")[0].strip()
    return None


def needed_libraries(binary):
    needed = set()
    out = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True,
                         check=True).stdout
    for m in re.finditer(r"\(NEEDED\)\s+Shared library: \[(.+?)\]", out):
        needed.add(m.group(1))
    paths = {}
    ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True, check=True).stdout
    for line in ldd.splitlines():
        m = re.match(r"\s*(\S+) => (\S+)", line)
        if m:
            paths[m.group(1)] = m.group(2)
        m = re.match(r"\s*(/\S+) \(0x", line)  # the dynamic loader, named by its path
        if m:
            paths[pathlib.Path(m.group(1)).name] = m.group(1)
    return {lib: paths.get(lib) for lib in needed}


def closure(packages):
    cmd = ["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests",
           "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances"] + packages
    out = subprocess.run(cmd, capture_output=True, text=True).stdout
    return {l.strip() for l in out.splitlines() if l and not l.startswith(" ") and "<" not in l}


def main():
    build_dir = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ROOT / "build").resolve()
    st = stages(DOCKERFILE.read_text())
    if len(st) < 2:
        sys.exit("check_docker: expected a build stage and a runtime stage")
    runtime = st[-1]
    packages = runtime_packages(runtime)
    if not packages:
        sys.exit("check_docker: the runtime stage installs no package")
    problems = []
    unknown = [p for p in packages
               if subprocess.run(["apt-cache", "show", p], capture_output=True).returncode != 0]
    problems += [f"runtime package '{p}' is not a Debian package here" for p in unknown]
    available = closure(packages) | closure(["apt"]) | {"libc6"}
    files = copied_files(runtime, build_dir)
    if not files:
        problems.append("the runtime stage copies nothing from the build stage")
    for f in files:
        if not f.exists():
            problems.append(f"the image copies {f}, which the build does not make")
            continue
        for lib, path in sorted(needed_libraries(f).items()):
            if not path or path == "not":
                problems.append(f"{f.name}: {lib} does not resolve on this machine")
                continue
            pkg = package_of(path)
            if pkg is None:
                problems.append(f"{f.name}: {lib} ({path}) belongs to no Debian package")
            elif pkg not in available:
                problems.append(f"{f.name}: {lib} comes from '{pkg}', which the runtime stage "
                                "does not install")
    names = ", ".join(f.name for f in files)
    if problems:
        print("check_docker: docker/Dockerfile's runtime stage is incomplete:")
        for p in problems:
            print("  - " + p)
        sys.exit(1)
    print(f"check_docker: ok ({names}; {len(packages)} packages installed, "
          f"{len(available)} with their dependencies and the base image's)")


if __name__ == "__main__":
    main()
