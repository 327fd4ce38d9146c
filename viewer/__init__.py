"""kitpipe.viewer: NIST's Kitting Viewer test method, and views of its runs.

It reads CRCL programs with the stage before it, ``kitpipe.crcl`` (NIST's text CRCL and CRCL
XML); ``kitpipe.viewer.evaluate.evaluate`` simulates a program against a workstation and scores it
as the 2013 Kitting Viewer does (see docs/evaluator.md).
"""
