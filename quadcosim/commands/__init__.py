"""One module per `quadcosim` subcommand: `add_parser(subparsers)` declares it, `handle(args)` runs it (exit code)."""
