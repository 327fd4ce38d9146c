"""kitpipe.viewer: NIST's Kitting Viewer test method, and views of its runs.

``kitpipe.viewer.crcl`` reads and writes CRCL programs (NIST's text CRCL and CRCL XML);
``kitpipe.viewer.evaluate.evaluate`` simulates a program against a workstation and scores it
as the 2013 Kitting Viewer does (see docs/evaluator.md).
"""
