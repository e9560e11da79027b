"""Whole jobs, one module per command: what each command computes and writes, and the text it prints.

The command line (:mod:`roadheader.cli`) only parses options and prints; everything else is here, on top of
the library, and callable from Python as it is.
"""
