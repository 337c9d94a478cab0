from rotdisp.cli import main

raise SystemExit(main())
