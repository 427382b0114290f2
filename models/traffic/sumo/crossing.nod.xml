<!-- crossing: the junction C and the ends of its four arms (models/traffic/sumo/README.md) -->
<nodes>
    <node id="C" x="0" y="0" type="priority"/>
    <node id="W" x="-20" y="0" type="priority"/>
    <node id="E" x="20" y="0" type="priority"/>
    <node id="N" x="0" y="20" type="priority"/>
    <node id="S" x="0" y="-20" type="priority"/>
</nodes>
