"""Sub-commands of the `jaxflick` CLI: each module has `register(subparsers)`."""
