#!/usr/bin/env python3
"""The one entry point of manylights: set up, build, test, render, bench, package.

    python3 build.py setup      virtual environment .venv/ (Python 3.11) with requirements.txt
    python3 build.py build      build the manyl_core wheel (C++17, -O3) and install it in .venv/
    python3 build.py test       setup + build + the whole pytest suite   [pytest args after --]
                                [--fast: skip the tests marked slow (Cycles references, images)],
                                then the light-tree tests against a build with debug checks
    python3 build.py render     setup + build + render a .blend headless through the add-on
    python3 build.py bench NAME setup + build + run tests/bench/bench_NAME.py
    python3 build.py package    setup + build + the Blender extension zip in dist/
                                [--legacy-scripts DIR: also the add-on for Blender < 4.2]

Every step is idempotent and does nothing when its inputs have not changed (stamps in build/).
"""
from __future__ import annotations

import argparse
import fcntl
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
VENV = ROOT / ".venv"
BUILD = ROOT / "build"
REQUIREMENTS = ROOT / "requirements.txt"
CORE = ROOT / "manyl_core"
VENV_PYTHON = VENV / "bin" / "python"


def log(message: str) -> None:
    print(f"[build.py] {message}", flush=True)


def run(cmd: list, **kwargs) -> None:
    result = subprocess.run([str(c) for c in cmd], **kwargs)
    if result.returncode != 0:
        sys.exit(f"[build.py] command failed ({result.returncode}): {' '.join(map(str, cmd))}")


def digest(paths: list[Path]) -> str:
    h = hashlib.sha256()
    for path in sorted(paths):
        h.update(str(path.relative_to(ROOT)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def stamp_matches(name: str, value: str) -> bool:
    stamp = BUILD / f"{name}.stamp"
    return stamp.exists() and stamp.read_text() == value


def write_stamp(name: str, value: str) -> None:
    BUILD.mkdir(exist_ok=True)
    (BUILD / f"{name}.stamp").write_text(value)


def find_python311() -> str:
    """An interpreter for the venv: bpy 5.0.1 exists only for CPython 3.11."""
    candidates = [sys.executable, shutil.which("python3.11"), "/usr/bin/python3.11",
                  "/usr/local/bin/python3.11"]
    for candidate in candidates:
        if not candidate or not Path(candidate).exists():
            continue
        out = subprocess.run([candidate, "-c", "import sys; print(sys.version_info[:2])"],
                             capture_output=True, text=True)
        if out.returncode == 0 and out.stdout.strip() == "(3, 11)":
            return candidate
    sys.exit("[build.py] Python 3.11 is required (the bpy 5.0.1 wheel exists only for 3.11); "
             "install python3.11 and run again.")


def setup() -> None:
    """Create .venv/ and install the pinned requirements when they changed."""
    if not VENV_PYTHON.exists():
        python = find_python311()
        log(f"creating virtual environment with {python}")
        run([python, "-m", "venv", VENV])
    key = digest([REQUIREMENTS])
    if stamp_matches("requirements", key):
        return
    log("installing pinned packages from requirements.txt")
    install = [str(VENV_PYTHON), "-m", "pip", "install", "--quiet", "--disable-pip-version-check",
               "-r", str(REQUIREMENTS)]
    if subprocess.run(install).returncode != 0:
        # A download can arrive damaged (seen once: bpy's 300 MB wheel failed its index hash);
        # one more try without the cache before giving up.
        log("pip install failed; trying once more without pip's cache")
        run(install + ["--no-cache-dir"])
    write_stamp("requirements", key)


def core_sources() -> list[Path]:
    files = [CORE / "pyproject.toml", CORE / "CMakeLists.txt"]
    files += [p for p in (CORE / "src").rglob("*") if p.is_file()]
    files += [p for p in (CORE / "python").rglob("*.py")]
    return files


def build() -> None:
    """Build the manyl_core wheel and install it, only when a source changed. One build at a
    time: a second build.py (a render started meanwhile) waits for the first."""
    setup()
    BUILD.mkdir(exist_ok=True)
    with open(BUILD / "build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        build_locked()


def build_locked() -> None:
    key = digest(core_sources())
    if stamp_matches("core", key):
        return
    wheels = BUILD / "wheels"
    if wheels.exists():
        shutil.rmtree(wheels)
    # A changed header rebuilds from scratch: an incremental build once kept an object compiled
    # against an older struct layout (a crash in lightcuts, gone after a clean build).
    headers = digest([p for p in (CORE / "src").rglob("*.h")] + [CORE / "CMakeLists.txt"])
    if not stamp_matches("core-headers", headers) and (BUILD / "cmake").exists():
        shutil.rmtree(BUILD / "cmake")
    log("building manyl_core (C++17, -O3)")
    run([VENV_PYTHON, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "--disable-pip-version-check", "-w", wheels, CORE])
    wheel = next(wheels.glob("manyl_core-*.whl"))
    run([VENV_PYTHON, "-m", "pip", "install", "--quiet", "--no-deps", "--force-reinstall",
         "--disable-pip-version-check", wheel])
    platlib = subprocess.run([VENV_PYTHON, "-c", "import sysconfig; print(sysconfig.get_paths()['platlib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    install_testing_module(BUILD / "cmake", Path(platlib))
    write_stamp("core", key)
    write_stamp("core-headers", headers)


def install_testing_module(cmake_trees: Path, site: Path) -> None:
    """Build the _testing target (the test-only C++ of manyl_core/src/testing/) in the CMake
    tree the wheel was just built in, and copy it beside the installed _core: the tests import
    manyl_core._testing; the wheel, and so the extension zip, never contain it."""
    caches = sorted(cmake_trees.glob("*/CMakeCache.txt"), key=lambda p: p.stat().st_mtime)
    if not caches:
        sys.exit(f"[build.py] no CMake tree under {cmake_trees} after building the wheel")
    tree = caches[-1].parent
    cmake = next(line.split("=", 1)[1] for line in caches[-1].read_text().splitlines()
                 if line.startswith("CMAKE_COMMAND:"))
    run([cmake, "--build", tree, "--target", "_testing"], stdout=subprocess.DEVNULL)
    module = next(tree.glob("_testing.*.so"))
    # A new file, never written through the old one: a venv copied with hard links (cp -al)
    # shares it with other venvs, whose tests would run this build's module (or die of SIGBUS
    # while it is rewritten under them).
    target = site / "manyl_core" / module.name
    target.unlink(missing_ok=True)
    shutil.copy2(module, target)


DEBUG_SITE = BUILD / "debug-site"


def build_debug() -> None:
    """The core once more with its invariant checks (check.h: MANYL_DEBUG_CHECKS, and the C++
    library's own bounds checks), into build/debug-site/ beside the release install; only when
    a source changed."""
    key = digest(core_sources())
    if stamp_matches("core-debug", key):
        return
    wheels = BUILD / "debug-wheels"
    for folder in (wheels, DEBUG_SITE):
        if folder.exists():
            shutil.rmtree(folder)
    if (BUILD / "cmake-debug").exists():
        shutil.rmtree(BUILD / "cmake-debug")
    log("building manyl_core with debug checks (MANYL_DEBUG_CHECKS)")
    run([VENV_PYTHON, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation",
         "--disable-pip-version-check", "-w", wheels,
         "--config-settings=build-dir=" + str(BUILD / "cmake-debug" / "{wheel_tag}"),
         "--config-settings=cmake.define.MANYL_DEBUG_CHECKS=ON", CORE])
    run([VENV_PYTHON, "-m", "pip", "install", "--quiet", "--no-deps", "--target", DEBUG_SITE,
         "--disable-pip-version-check", next(wheels.glob("manyl_core-*.whl"))])
    install_testing_module(BUILD / "cmake-debug", DEBUG_SITE)
    write_stamp("core-debug", key)


#: The tests run a second time against the debug build (tree invariants checked on every build).
DEBUG_TESTS = ["tests/core/test_light_tree.py", "tests/core/test_lightcuts.py"]


def venv_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


#: Debian packages for the tests that run a real Blender: `blender -b` (3.4) and its viewport
#: in a window on a virtual screen (Xvfb, with Mesa's software OpenGL).
BLENDER_PACKAGES = ["blender", "xvfb", "xauth", "libgl1-mesa-dri"]


def ensure_blender() -> None:
    """tests/addon/test_integration.py runs a real Blender binary (`blender -b`, and its
    viewport under xvfb-run) when one is on PATH. The only one that installs here is Debian's
    `blender` package (3.4, about a minute): install it and Xvfb when missing, as root with
    apt-get, unless MANYL_NO_BLENDER_INSTALL is set. Otherwise those tests skip and say why."""
    if (shutil.which("blender") and shutil.which("xvfb-run")) or os.environ.get("MANYL_NO_BLENDER_INSTALL"):
        return
    if not shutil.which("apt-get") or os.geteuid() != 0:
        log("no blender binary or xvfb-run and no root apt-get: the real-Blender tests will be skipped")
        return
    log("installing Debian's blender and xvfb packages for the real-Blender tests (about a minute)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    install = ["apt-get", "install", "-y", "--no-install-recommends", *BLENDER_PACKAGES]
    result = subprocess.run(install, **quiet)
    if result.returncode != 0:  # the package lists may be missing or stale
        subprocess.run(["apt-get", "update"], **quiet)
        result = subprocess.run(install, **quiet)
    if result.returncode != 0:
        log("apt-get install failed; the real-Blender tests will be skipped:\n"
            + result.stderr.strip()[-1000:])


def test(pytest_args: list[str]) -> None:
    if "--fast" in pytest_args:
        pytest_args = [a for a in pytest_args if a != "--fast"] + ["-m", "not slow"]
    build()
    ensure_blender()
    # The whole suite unless the arguments name test paths of their own.
    paths = [] if any(Path(a.split("::")[0]).exists() for a in pytest_args) else ["tests"]
    result = subprocess.run([str(VENV_PYTHON), "-m", "pytest", *paths, *pytest_args],
                            cwd=ROOT, env=venv_env())
    if result.returncode != 0 or paths == []:
        sys.exit(result.returncode)
    build_debug()
    env = venv_env()
    env["PYTHONPATH"] = str(DEBUG_SITE) + os.pathsep + env["PYTHONPATH"]
    env["MANYL_EXPECT_DEBUG_CHECKS"] = "1"
    log("the light-tree and lightcuts tests again, against the debug build")
    result = subprocess.run([str(VENV_PYTHON), "-m", "pytest", "-q", *DEBUG_TESTS, *pytest_args],
                            cwd=ROOT, env=env)
    sys.exit(result.returncode)


def render(args: list[str]) -> None:
    build()
    result = subprocess.run([str(VENV_PYTHON), "-m", "addon.headless", *args],
                            cwd=ROOT, env=venv_env())
    sys.exit(result.returncode)


def bench(args: list[str]) -> None:
    build()
    benches = sorted(p.stem.removeprefix("bench_") for p in (ROOT / "tests" / "bench").glob("bench_*.py"))
    if not args or args[0] not in benches:
        sys.exit(f"[build.py] usage: build.py bench NAME [options]; NAME is one of: {', '.join(benches)}")
    script = ROOT / "tests" / "bench" / f"bench_{args[0]}.py"
    result = subprocess.run([str(VENV_PYTHON), str(script), *args[1:]], cwd=ROOT, env=venv_env())
    sys.exit(result.returncode)


def package(args: list[str]) -> None:
    build()
    result = subprocess.run([str(VENV_PYTHON), "-m", "addon.package", *args], cwd=ROOT,
                            env=venv_env())
    sys.exit(result.returncode)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("command", choices=["setup", "build", "test", "render", "bench", "package"])
    parser.add_argument("rest", nargs=argparse.REMAINDER)
    ns = parser.parse_args()
    rest = ns.rest[1:] if ns.rest[:1] == ["--"] else ns.rest
    if ns.command == "setup":
        setup()
    elif ns.command == "build":
        build()
    elif ns.command == "test":
        test(rest)
    elif ns.command == "render":
        render(rest)
    elif ns.command == "bench":
        bench(rest)
    elif ns.command == "package":
        package(rest)


if __name__ == "__main__":
    main()
