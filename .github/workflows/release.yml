# Release: wheels for every platform with cibuildwheel, an sdist, and trusted publishing to PyPI.
# A maintainer runs it by pushing a tag v* (or by hand: Actions > release > Run workflow, which
# builds and tests without publishing). The configuration of the builds is [tool.cibuildwheel]
# in pyproject.toml: each wheel is tested in a fresh environment with tests/packaging/smoke.py.
# The project's own CI (.ci/run, bash scripts/test.sh) builds and tests the Linux x86_64 wheel on
# every change; the other platforms are built here only.
name: release
on:
  push:
    tags: ["v*"]
  workflow_dispatch:

jobs:
  wheels:
    name: wheels ${{ matrix.os }}
    runs-on: ${{ matrix.os }}
    strategy:
      fail-fast: false
      matrix:
        # ubuntu-24.04-arm: Linux aarch64 natively (no emulation); macos-13: x86_64; macos-14: arm64
        os: [ubuntu-latest, ubuntu-24.04-arm, macos-13, macos-14, windows-latest]
    steps:
      - uses: actions/checkout@v4
      - uses: pypa/cibuildwheel@v2.22
      - uses: actions/upload-artifact@v4
        with:
          name: wheels-${{ matrix.os }}
          path: wheelhouse/*.whl

  sdist:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - run: pipx run build --sdist
      - uses: actions/upload-artifact@v4
        with:
          name: sdist
          path: dist/*.tar.gz

  publish:
    needs: [wheels, sdist]
    if: startsWith(github.ref, 'refs/tags/v')
    runs-on: ubuntu-latest
    environment: pypi
    permissions:
      id-token: write  # trusted publishing: no token is stored in the repository
    steps:
      - uses: actions/download-artifact@v4
        with:
          path: dist
          merge-multiple: true
      - uses: pypa/gh-action-pypi-publish@release/v1
