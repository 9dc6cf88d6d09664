<?xml version="1.0" encoding="UTF-8" standalone="no"?>
<catalog xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog" prefer="public">
    <uri id="semrob" name="http://semrob.org/ontology/semrob.owl" uri="semrob.ttl"/>
    <uri id="semrob-package" name="package://semrob/ontology/semrob.owl" uri="semrob.ttl"/>
    <uri id="semrob-knowrob" name="http://semrob.org/ontology/semrob-knowrob.owl" uri="semrob-knowrob.ttl"/>
    <uri id="semrob-knowrob-package" name="package://semrob/ontology/semrob-knowrob.owl" uri="semrob-knowrob.ttl"/>
</catalog>
