<!-- crossing: two one-way one-lane roads, W -> C -> E and S -> C -> N (models/traffic/sumo/README.md) -->
<edges>
    <edge id="WC" from="W" to="C" numLanes="1" priority="2"/>
    <edge id="CE" from="C" to="E" numLanes="1" priority="2"/>
    <edge id="SC" from="S" to="C" numLanes="1" priority="1"/>
    <edge id="CN" from="C" to="N" numLanes="1" priority="1"/>
</edges>
