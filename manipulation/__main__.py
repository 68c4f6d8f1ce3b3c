from manipulation.cli import main

raise SystemExit(main())
