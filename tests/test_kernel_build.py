"""Building the compiled engine: cache key, file lock, parallel units, stale files, no compiler, build-kernel.

The lock and cache tests compile one-function C++ files (a fraction of a second) through a
``$CXX`` wrapper that logs every compilation, into an empty ``$COOPID_NATIVE_CACHE``; only the
tests marked as needing the real engine use it, and only when it is cached already.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from coopid import engine
from coopid.cli import main
from coopid.engine import builder, toolchain
from coopid.exceptions import KernelBuildError

GXX = shutil.which("g++")
pytestmark = pytest.mark.skipif(GXX is None, reason="no g++")
SRC = Path(__file__).resolve().parents[1] / "src"


@pytest.fixture
def cxx(tmp_path, monkeypatch):
    """A $CXX that logs each compilation ('start'/'end' with times) and waits 2 s in it."""
    log = tmp_path / "cxx.log"
    wrapper = tmp_path / "cxx-wrapper"
    wrapper.write_text(f"""#!/bin/sh
case "$1" in --version) exec {GXX} "$@";; esac
echo "start $(date +%s.%N)" >> {log}
sleep "${{CXX_DELAY:-0}}"
{GXX} "$@"; rc=$?
echo "end $(date +%s.%N)" >> {log}
exit $rc
""")
    wrapper.chmod(0o755)
    monkeypatch.setenv("CXX", str(wrapper))
    monkeypatch.setenv("COOPID_NATIVE_CACHE", str(tmp_path / "cache"))
    return log


def compilations(log: Path) -> int:
    return log.read_text().count("start") if log.is_file() else 0


@pytest.fixture
def tiny(tmp_path) -> builder.Recipe:
    src = tmp_path / "tiny.cpp"
    src.write_text('extern "C" int answer(void) { return 42; }\n')
    return builder.Recipe(sources=(src,), name="tiny")


CHILD = """
import json, sys, time
from pathlib import Path
from coopid.engine.builder import Recipe, load
recipe = Recipe(sources=(Path(sys.argv[1]),), name="tiny")
t0 = time.time()
lib = load(recipe)
print(json.dumps({"t0": t0, "answer": lib.answer()}))
"""


def test_two_libraries_build_one_after_the_other(cxx, tmp_path, monkeypatch):
    """Two different libraries asked for at once: one build at a time in the cache folder."""
    import threading

    monkeypatch.setenv("CXX_DELAY", "1")
    monkeypatch.setenv("COOPID_BUILD_JOBS", "1")
    recipes = []
    for name in ("one", "two"):
        src = tmp_path / f"{name}.cpp"
        src.write_text(f'extern "C" int {name}(void) {{ return 1; }}\n')
        recipes.append(builder.Recipe(sources=(src,), name=name))
    threads = [threading.Thread(target=builder.load, args=(r,)) for r in recipes]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    kinds = [line.split()[0] for line in cxx.read_text().splitlines()]
    # each build: its unit, the key stub, the link; never two builds interleaved
    assert kinds == ["start", "end"] * 6
    assert (tmp_path / "cache" / builder.COMPILE_LOCK).is_file()


def test_the_units_of_one_library_compile_in_parallel(cxx, tmp_path, monkeypatch):
    monkeypatch.setenv("CXX_DELAY", "1")
    monkeypatch.setenv("COOPID_BUILD_JOBS", "2")
    sources = []
    for name in ("a", "b"):
        src = tmp_path / f"{name}.cpp"
        src.write_text(f'extern "C" int {name}(void) {{ return {len(sources) + 1}; }}\n')
        sources.append(src)
    lib = builder.load(builder.Recipe(sources=tuple(sources), name="two-units"))
    assert (lib.a(), lib.b()) == (1, 2)
    events = sorted((float(t), k) for k, t in (line.split() for line in cxx.read_text().splitlines()))
    running = peak = 0
    for _, kind in events:
        running += 1 if kind == "start" else -1
        peak = max(peak, running)
    assert peak == 2 and compilations(cxx) == 4  # two units at once, then the stub, then the link


@pytest.mark.parametrize("raw", ["x", "0", "-2"])
def test_a_bad_build_job_count_is_named(monkeypatch, raw):
    monkeypatch.setenv("COOPID_BUILD_JOBS", raw)
    with pytest.raises(KernelBuildError, match="COOPID_BUILD_JOBS"):
        builder.build_jobs()


def test_two_processes_building_at_once_compile_once(cxx, tiny, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(SRC), "CXX_DELAY": "3"}
    procs = [subprocess.Popen([sys.executable, "-c", CHILD, str(tiny.sources[0])], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    results = [json.loads(o[0].strip().splitlines()[-1]) for o in outs]
    assert [r["answer"] for r in results] == [42, 42]
    assert compilations(cxx) == 3  # the unit, the key stub, the link: once
    end = float(cxx.read_text().split("end ")[1].split()[0])
    assert all(r["t0"] < end for r in results)  # both asked while it compiled: one waited
    lib_files = sorted(p.name for p in (tmp_path / "cache").iterdir() if p.suffix == ".so")
    assert lib_files == [builder.library_path(tiny).name]


def test_checks_do_not_compile(cxx, tiny):
    assert builder.can_build(tiny) is None
    with pytest.raises(KernelBuildError, match="not built"):
        builder.load(tiny, auto_build=False)
    assert compilations(cxx) == 0
    assert builder.load(tiny).answer() == 42 and compilations(cxx) == 3
    assert builder.load(tiny).answer() == 42 and builder.build(tiny) and compilations(cxx) == 3
    builder.build(tiny, force=True)
    assert compilations(cxx) == 6


def test_import_availability_and_test_collection_never_compile(cxx, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    check = ("from coopid.engine import KERNEL; import coopid.tuning.rollout; "
             "print(KERNEL.available(), KERNEL.can_build(), KERNEL.needs_build())")
    out = subprocess.run([sys.executable, "-c", check], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True"]
    test_file = Path(__file__).with_name("test_rollout_conformance.py")
    subprocess.run([sys.executable, "-m", "pytest", "-q", "--collect-only", "-p", "no:cacheprovider",
                    str(test_file)], env=env, capture_output=True, text=True, check=True, cwd=tmp_path)
    assert compilations(cxx) == 0


def test_cache_key_covers_compiler_flags_sources_and_headers(cxx, tiny, tmp_path, monkeypatch):
    header = tmp_path / "version.hpp"
    header.write_text("#define V 1\n")
    base = builder.Recipe(sources=tiny.sources, key_files=(header,), name="tiny")
    key = builder.cache_key(base)
    assert builder.cache_key(builder.Recipe(sources=tiny.sources, key_files=(header,), name="tiny")) == key
    assert builder.cache_key(builder.Recipe(sources=tiny.sources, key_files=(header,), defines=("X=1",))) != key
    assert builder.cache_key(builder.Recipe(sources=tiny.sources, key_files=(header,), options=("-O0",))) != key
    header.write_text("#define V 2\n")
    assert builder.cache_key(base) != key
    header.write_text("#define V 1\n")
    tiny.sources[0].write_text('extern "C" int answer(void) { return 43; }\n')
    assert builder.cache_key(base) != key
    tiny.sources[0].write_text('extern "C" int answer(void) { return 42; }\n')
    other = tmp_path / "other-cxx"
    other.symlink_to(os.environ["CXX"])
    monkeypatch.setenv("CXX", str(other))
    assert builder.cache_key(base) == key  # the same compiler under another name
    monkeypatch.setenv("CXX", GXX)
    assert builder.cache_key(base) != key


def test_a_truncated_library_is_rebuilt(cxx, tiny):
    out = builder.library_path(tiny)
    out.parent.mkdir(parents=True)
    out.write_bytes(b"\x7fELF\x02\x01\x01" + b"\0" * 40)  # the start of a shared library, cut off
    with pytest.raises(KernelBuildError, match="does not load"):
        builder.load(tiny, auto_build=False)
    assert builder.load(tiny).answer() == 42 and compilations(cxx) == 3


def test_a_library_with_another_key_is_stale_and_rebuilt(cxx, tiny, tmp_path):
    foreign = builder.Recipe(sources=tiny.sources, defines=("FOREIGN",), name="tiny")
    shutil.copy(builder.build(foreign), tmp_path / "foreign.so")
    out = builder.library_path(tiny)
    shutil.copy(tmp_path / "foreign.so", out)
    with pytest.raises(KernelBuildError, match="stale"):
        builder.load(tiny, auto_build=False)
    assert builder.load(tiny).answer() == 42 and compilations(cxx) == 6
    assert builder.load(tiny, auto_build=False).answer() == 42


def test_a_failed_build_is_reported_and_retried_only_when_asked(cxx, tmp_path):
    bad = tmp_path / "bad.cpp"
    bad.write_text("this is not C++\n")
    recipe = builder.Recipe(sources=(bad,), name="bad")
    for _ in range(2):
        with pytest.raises(KernelBuildError, match="compiling bad-.* failed at bad.cpp"):
            builder.load(recipe)
    assert compilations(cxx) == 2  # the unit and the stub; the second automatic build did not compile again
    with pytest.raises(KernelBuildError, match="not C"):
        builder.build(recipe)
    assert compilations(cxx) == 4


@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-compiler"))
    monkeypatch.setenv("COOPID_NATIVE_CACHE", str(tmp_path / "cache"))
    engine.KERNEL.reset()
    yield
    engine.KERNEL.reset()


def test_without_a_compiler_one_notice_and_the_python_loop(no_compiler, fixed_system, capsys):
    from coopid.tuning.rollout import BatchRollout

    assert not engine.KERNEL.can_build() and "no C++ compiler" in engine.KERNEL.reason
    assert not engine.KERNEL.available() and not engine.KERNEL.needs_build()
    assert BatchRollout(fixed_system).rollout_path() == "python"
    assert BatchRollout(fixed_system).rollout_path() == "python"
    err = capsys.readouterr().err
    assert err.count("coopid: the compiled engine is unavailable") == 1 and "Python closed loop" in err
    with pytest.raises(KernelBuildError, match="no C\\+\\+ compiler"):
        BatchRollout(fixed_system, backend="engine").rollout_path()
    assert main(["build-kernel"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no C++ compiler" in err


def test_pinocchio_exported_definitions_are_read_from_its_cmake_targets():
    root = toolchain.prefix()
    if root is None:
        pytest.skip("no cmeel.prefix")
    defines, source = toolchain.compile_definitions(root)
    assert source.endswith("pinocchioTargets.cmake")
    assert set(toolchain.FALLBACK_DEFINES) <= set(defines)  # what was hand-copied before
    assert not any("$<" in d for d in defines)


def test_one_library_of_every_source_keyed_by_every_header():
    if toolchain.prefix() is None:
        pytest.skip("no cmeel.prefix")
    recipe = engine.KERNEL.recipe()
    folder = Path(engine.__file__).with_name("cpp")
    assert set(recipe.sources) == set(folder.glob("*.cpp")) and len(recipe.sources) > 1
    assert set(folder.glob("*.h*")) <= set(recipe.key_files)  # a change of a header rebuilds it
    assert not any(d.startswith(("PINOCCHIO_WITH_COLLISION", "COAL_")) for d in recipe.defines)
    assert "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION" in recipe.defines
    for src in (*recipe.sources, *folder.glob("*.h*")):  # Pinocchio's models arrive as descriptions
        assert "serialization" not in src.read_text()


def test_definitions_fall_back_without_cmake_files(tmp_path):
    assert toolchain.compile_definitions(tmp_path / "empty") == (toolchain.FALLBACK_DEFINES, "fallback")
    cm = tmp_path / "lib" / "cmake"
    (cm / "pinocchio").mkdir(parents=True)
    (cm / "dep").mkdir()
    (cm / "pinocchio" / "pinocchioTargets.cmake").write_text(
        'set_target_properties(pinocchio::pinocchio_headers PROPERTIES\n'
        '  INTERFACE_COMPILE_DEFINITIONS "A=1;B"\n  INTERFACE_INCLUDE_DIRECTORIES "x"\n)\n'
        'set_target_properties(pinocchio::pinocchio_default PROPERTIES\n'
        '  INTERFACE_COMPILE_DEFINITIONS "C;\\$<TARGET_PROPERTY:dep::dep,INTERFACE_COMPILE_DEFINITIONS>"\n)\n'
        'set_target_properties(pinocchio::pinocchio_parsers PROPERTIES\n'
        '  INTERFACE_COMPILE_DEFINITIONS "NOT_USED"\n)\n')
    (cm / "dep" / "depTargets.cmake").write_text(
        'set_target_properties(dep::dep PROPERTIES\n  INTERFACE_COMPILE_DEFINITIONS "D=2"\n)\n')
    assert toolchain.compile_definitions(tmp_path)[0] == ("A=1", "B", "C", "D=2")


def test_build_kernel_when_up_to_date_compiles_nothing(capsys):
    from coopid.cli.build_kernel import kernels

    for kernel in kernels():
        if not kernel.available():
            pytest.skip(f"the {kernel.what} is not cached: {kernel.reason}")
    assert main(["build-kernel"]) == 0
    out = capsys.readouterr().out
    assert "building" not in out
    for kernel in kernels():
        assert f"{kernel.what} up to date: {kernel.library_path()}" in out


@pytest.mark.parametrize("raw", ["x", "0", "-1", "1.5"])
def test_a_bad_thread_count_is_named(monkeypatch, raw):
    from coopid.engine.library import default_threads
    from coopid.exceptions import InvalidArgument

    monkeypatch.setenv("COOPID_NATIVE_THREADS", raw)
    with pytest.raises(InvalidArgument, match="COOPID_NATIVE_THREADS"):
        default_threads()
    monkeypatch.setenv("COOPID_NATIVE_THREADS", "3")
    assert default_threads() == 3
    monkeypatch.delenv("COOPID_NATIVE_THREADS")
    assert 1 <= default_threads() <= 2


def test_a_switched_off_engine_is_not_used_unless_asked_for(monkeypatch, fixed_system):
    from coopid.tuning.rollout import BatchRollout

    monkeypatch.setenv("COOPID_NATIVE", "0")
    assert not engine.KERNEL.use()
    assert BatchRollout(fixed_system).rollout_path() == "python"
