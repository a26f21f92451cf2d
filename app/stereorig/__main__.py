from stereorig.cli import main

raise SystemExit(main())
