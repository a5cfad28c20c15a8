"""The `pathfollow` command line."""
