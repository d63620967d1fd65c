"""Command-line tools on top of core, nodes and bag."""
