"""Modules that more than one built-in plugin reads: the only place one plugin imports another's data.

Each module here says in its docstring whose data it holds and who reads it.
"""
