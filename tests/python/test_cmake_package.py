"""ipilc as a CMake package (issue 9): a C++ project outside the tree (tests/consumer) builds the
README's C++ example against ipilc three ways -- find_package against an installed prefix,
add_subdirectory of the source tree, find_package from the pip-installed wheel (get_cmake_dir) --
and its E_p must be the Python package's. Also: a subproject defines no firmware_sim or test
targets, a version the package does not accept is CMake's version error, a missing Eigen is one
paragraph, and the version is the same everywhere."""

import os
import pathlib
import re
import subprocess
import sysconfig

import pytest

import ipilc

pytestmark = pytest.mark.slow  # each test configures and builds a C++ project (a minute or more in all)

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONSUMER = ROOT / "tests" / "consumer"
SYSTEM_EIGEN = pathlib.Path("/usr/share/eigen3/cmake/Eigen3Config.cmake")
CMEEL = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
NO_SYSTEM = "-DCMAKE_IGNORE_PREFIX_PATH=/usr;/usr/local"  # as if libeigen3-dev were not installed
TOOL_TARGETS = {"firmware_sim", "ipilc_bench", "test_instantiations", "test_no_malloc", "test_embedded"}


def cmake(*args, cwd=None, check=True):
    proc = subprocess.run(["cmake", *map(str, args)], capture_output=True, text=True, cwd=cwd)
    if check and proc.returncode != 0:
        pytest.fail(f"cmake {' '.join(map(str, args))}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def example(tmp_path_factory):
    """The README's C++ example, as a file."""
    readme = (ROOT / "README.md").read_text()
    src = tmp_path_factory.mktemp("example") / "example.cpp"
    src.write_text(re.search(r"```cpp\n(.*?)```", readme, re.S).group(1))
    return src


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    """ipilc installed by `cmake --install` into a fresh prefix (nothing built: header-only)."""
    tmp = tmp_path_factory.mktemp("install")
    cmake(
        "-S",
        ROOT,
        "-B",
        tmp / "build",
        "-DIPILC_BUILD_TESTS=OFF",
        "-DIPILC_BUILD_BENCH=OFF",
        "-DIPILC_BUILD_FIRMWARE_SIM=OFF",
        f"-DCMAKE_INSTALL_PREFIX={tmp / 'prefix'}",
    )
    cmake("--install", tmp / "build")
    return tmp / "prefix"


def consume(build, example, *defines):
    """Configures, builds and runs the consumer; returns (configure output, E_p of k = 1..30)."""
    out = cmake("-S", CONSUMER, "-B", build, "-G", "Unix Makefiles", f"-DEXAMPLE={example}", *defines).stdout
    cmake("--build", build, "-j2")
    lines = subprocess.run([str(build / "example")], check=True, capture_output=True, text=True).stdout.split("\n")
    return out, [float(line.split()[1]) for line in lines[:30]]


def assert_errors_of_python(errors):
    case = ipilc.paper_case("stable")
    expected = ipilc.IPILC(case.model, **case.tuning).run(case.task, 30).errors
    assert errors == pytest.approx([float(f"{e:.3e}") for e in expected], rel=1e-12)  # printed %.3e
    assert errors[-1] < 1e-12


def eigen_dir(configure_output):
    return re.search(r"consumer: Eigen from (\S+)", configure_output).group(1)


def require_system_eigen():
    if not SYSTEM_EIGEN.exists():
        msg = f"no system Eigen ({SYSTEM_EIGEN}; tests/run.sh installs libeigen3-dev)"
        if os.environ.get("IPILC_REQUIRE_DEBIAN") == "1":
            pytest.fail(msg)
        pytest.skip(msg)


def test_find_package_in_installed_prefix_with_system_eigen(prefix, example, tmp_path):
    require_system_eigen()
    out, errors = consume(tmp_path / "b", example, f"-DCMAKE_PREFIX_PATH={prefix}")
    assert eigen_dir(out) == str(SYSTEM_EIGEN.parent)
    assert_errors_of_python(errors)


def test_find_package_in_installed_prefix_with_cmeel_eigen(prefix, example, tmp_path):
    out, errors = consume(tmp_path / "b", example, f"-DCMAKE_PREFIX_PATH={prefix};{CMEEL.parent}", NO_SYSTEM)
    assert pathlib.Path(eigen_dir(out)).is_relative_to(CMEEL)
    assert_errors_of_python(errors)


def test_find_package_from_the_installed_wheel(example, tmp_path):
    """Only ipilc_DIR: the headers of this very module, Eigen from the cmeel-eigen installed with it."""
    cmake_dir = pathlib.Path(ipilc.get_cmake_dir())
    assert (pathlib.Path(ipilc.get_include()) / "ipilc.hpp").is_file()
    assert cmake_dir.is_relative_to(pathlib.Path(ipilc.__file__).parent)
    out, errors = consume(tmp_path / "b", example, f"-Dipilc_DIR={cmake_dir}", NO_SYSTEM)
    assert pathlib.Path(eigen_dir(out)).is_relative_to(CMEEL)
    assert_errors_of_python(errors)


def test_add_subdirectory_defines_only_the_library(example, tmp_path):
    out, errors = consume(tmp_path / "b", example, f"-DIPILC_SOURCE_DIR={ROOT}", f"-DCMAKE_PREFIX_PATH={CMEEL.parent}")
    assert_errors_of_python(errors)
    targets = set(re.findall(r"^\.\.\. (\S+)", cmake("--build", tmp_path / "b", "--target", "help").stdout, re.M))
    assert "example" in targets and not targets & TOOL_TARGETS, targets
    # ... unless asked: the same build with the tests and firmware_sim turned on has them.
    cmake("-S", CONSUMER, "-B", tmp_path / "b", "-DIPILC_BUILD_TESTS=ON", "-DIPILC_BUILD_FIRMWARE_SIM=ON")
    targets = set(re.findall(r"^\.\.\. (\S+)", cmake("--build", tmp_path / "b", "--target", "help").stdout, re.M))
    assert TOOL_TARGETS - {"ipilc_bench"} <= targets, targets


@pytest.mark.parametrize("wanted", ["0.3", "1.0", "0.1"])
def test_incompatible_version_is_cmakes_version_error(prefix, example, tmp_path, wanted):
    (tmp_path / "CMakeLists.txt").write_text(
        "cmake_minimum_required(VERSION 3.21)\nproject(c LANGUAGES CXX)\n"
        f"find_package(ipilc {wanted} CONFIG REQUIRED)\n"
    )
    proc = cmake("-S", tmp_path, "-B", tmp_path / "b", f"-DCMAKE_PREFIX_PATH={prefix};{CMEEL.parent}", check=False)
    assert proc.returncode != 0
    assert re.search(rf"ipilcConfig\.cmake, version: {re.escape(ipilc.__version__)}", proc.stderr), proc.stderr


def assert_eigen_paragraph(proc):
    assert proc.returncode != 0
    text = " ".join(proc.stderr.split())  # CMake wraps messages
    assert "ipilc needs Eigen 3.4 (headers only) and none found" in text, proc.stderr
    assert "`pip install cmeel-eigen`" in text and "`apt-get install libeigen3-dev`" in text, proc.stderr
    assert "Could not find a package configuration file" not in text, proc.stderr  # no wall of search paths
    assert text.count("CMake Error") == 1, proc.stderr


def test_missing_eigen_is_one_paragraph(tmp_path):
    assert_eigen_paragraph(
        cmake("-S", ROOT, "-B", tmp_path / "b", NO_SYSTEM, "-DIPILC_EIGEN_FROM_PYTHON=OFF", check=False)
    )


def test_missing_eigen_for_a_consumer_is_the_same_paragraph(prefix, example, tmp_path):
    assert_eigen_paragraph(
        cmake(
            "-S",
            CONSUMER,
            "-B",
            tmp_path / "b",
            f"-DEXAMPLE={example}",
            f"-DCMAKE_PREFIX_PATH={prefix}",
            NO_SYSTEM,
            check=False,
        )
    )


def test_one_version():
    cmakelists = (ROOT / "CMakeLists.txt").read_text()
    version = re.search(r"project\(ipilc VERSION ([0-9.]+)", cmakelists).group(1)
    assert ipilc.__version__ == version
    config_version = (pathlib.Path(ipilc.get_cmake_dir()) / "ipilcConfigVersion.cmake").read_text()
    assert f'set(PACKAGE_VERSION "{version}")' in config_version


def test_installed_headers_are_the_source_headers(prefix):
    src = ROOT / "cpp" / "include"
    for installed in (prefix / "include", pathlib.Path(ipilc.get_include())):
        files = sorted(p.relative_to(installed) for p in installed.rglob("*.hpp"))
        assert files == sorted(p.relative_to(src) for p in src.rglob("*.hpp"))
        assert all((installed / f).read_bytes() == (src / f).read_bytes() for f in files)
