<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-20T16:35:19.952856+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="crossing.nod.xml"/>
        <edge-files value="crossing.edg.xml"/>
    </input>

    <output>
        <output-file value="crossing.net.xml"/>
    </output>

    <junctions>
        <no-internal-links value="true"/>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="20.00,20.00" convBoundary="0.00,0.00,40.00,40.00" origBoundary="-20.00,-20.00,20.00,20.00" projParameter="!"/>

    <edge id="CE" from="C" to="E" priority="2">
        <lane id="CE_0" index="0" speed="13.89" length="20.00" shape="27.20,18.40 40.00,18.40"/>
    </edge>
    <edge id="CN" from="C" to="N" priority="1">
        <lane id="CN_0" index="0" speed="13.89" length="20.00" shape="21.60,24.00 21.60,40.00"/>
    </edge>
    <edge id="SC" from="S" to="C" priority="1">
        <lane id="SC_0" index="0" speed="13.89" length="20.00" shape="21.60,0.00 21.60,12.80"/>
    </edge>
    <edge id="WC" from="W" to="C" priority="2">
        <lane id="WC_0" index="0" speed="13.89" length="20.00" shape="0.00,18.40 16.00,18.40"/>
    </edge>

    <junction id="C" type="priority" x="20.00" y="20.00" incLanes="SC_0 WC_0" intLanes="" shape="20.00,24.00 23.20,24.00 23.64,21.78 24.20,21.00 24.98,20.44 25.98,20.11 27.20,20.00 27.20,16.80 24.98,16.36 24.20,15.80 23.64,15.02 23.31,14.02 23.20,12.80 20.00,12.80 19.56,15.02 19.00,15.80 18.22,16.36 17.22,16.69 16.00,16.80 16.00,20.00 18.22,20.44 19.00,21.00 19.56,21.78 19.89,22.78">
        <request index="0" response="0100" foes="0100"/>
        <request index="1" response="1100" foes="1100"/>
        <request index="2" response="0000" foes="0011"/>
        <request index="3" response="0000" foes="0010"/>
    </junction>
    <junction id="E" type="dead_end" x="40.00" y="20.00" incLanes="CE_0" intLanes="" shape="40.00,16.80 40.00,20.00"/>
    <junction id="N" type="dead_end" x="20.00" y="40.00" incLanes="CN_0" intLanes="" shape="23.20,40.00 20.00,40.00"/>
    <junction id="S" type="dead_end" x="20.00" y="0.00" incLanes="" intLanes="" shape="20.00,0.00 23.20,0.00"/>
    <junction id="W" type="dead_end" x="0.00" y="20.00" incLanes="" intLanes="" shape="0.00,20.00 0.00,16.80"/>

    <connection from="SC" to="CE" fromLane="0" toLane="0" dir="r" state="m"/>
    <connection from="SC" to="CN" fromLane="0" toLane="0" dir="s" state="m"/>
    <connection from="WC" to="CE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="WC" to="CN" fromLane="0" toLane="0" dir="l" state="M"/>

</net>
