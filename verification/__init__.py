"""Verification: tables and figures comparing both engines with each other and with the paper."""
