"""Cache invalidation across kernel files (rotdisp.kernelcache)."""

from rotdisp import kernelcache


def test_stamp_changes_with_any_file_of_the_group(tmp_path, monkeypatch):
    for name in ("a", "b"):
        (tmp_path / f"{name}.py").write_text(f"# {name}\n")
    monkeypatch.setitem(kernelcache.KERNEL_GROUPS, tmp_path.resolve(), ("a", "b"))
    kernelcache._group_of.cache_clear()
    before = kernelcache.kernels_stamp(tmp_path.resolve())
    (tmp_path / "b.py").write_text("# b, edited\n")
    assert kernelcache.kernels_stamp(tmp_path.resolve()) != before
    assert kernelcache._group_of(str(tmp_path / "a.py")) == tmp_path.resolve()
    assert kernelcache._group_of(str(tmp_path / "c.py")) is None  # not a kernel module of the group
    kernelcache._group_of.cache_clear()


def test_monte_carlo_and_dem_kernels_use_the_group_locator():
    """Fails if a numba release drops the (private) locator registry: then cached kernels are only
    invalidated per file again, and this module needs a new hook."""
    assert kernelcache.INSTALLED
    from rotdisp.dem import forces
    from rotdisp.montecarlo import kernel as montecarlo

    for kernel in (montecarlo._power_sums, forces.compute_forces):
        assert type(kernel._cache._impl._locator).__name__.startswith("KernelGroup")
