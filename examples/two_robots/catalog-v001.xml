<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<catalog prefer="public" xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">
    <uri id="User Entered Import Resolution" name="https://kitpipe.dev/ontology/kitting.owl" uri="../../ontology/kitting.owl"/>
</catalog>
