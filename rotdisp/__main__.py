"""``python -m rotdisp``: the same as the ``rotdisp`` command (:func:`rotdisp.cli.main`)."""

from rotdisp.cli import main

if __name__ == "__main__":  # importing the module (the API reference does) runs nothing
    raise SystemExit(main())
