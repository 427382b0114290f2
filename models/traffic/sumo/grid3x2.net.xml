<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-20T16:33:04.530812+00:00 by Eclipse SUMO netgenerate 1.28.0
<netgenerateConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netgenerateConfiguration.xsd">

    <grid_network>
        <grid value="true"/>
        <grid.length value="20"/>
        <grid.x-number value="3"/>
        <grid.y-number value="2"/>
    </grid_network>

    <output>
        <output-file value="grid3x2.net.xml"/>
    </output>

    <building_defaults>
        <default.lanenumber value="1"/>
    </building_defaults>

    <junctions>
        <no-internal-links value="true"/>
        <no-turnarounds value="true"/>
    </junctions>

</netgenerateConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,40.00,20.00" origBoundary="0.00,0.00,40.00,20.00" projParameter="!"/>

    <edge id="A0A1" from="A0" to="A1" priority="-1">
        <lane id="A0A1_0" index="0" speed="13.89" length="20.00" shape="1.60,3.20 1.60,16.80"/>
    </edge>
    <edge id="A0B0" from="A0" to="B0" priority="-1">
        <lane id="A0B0_0" index="0" speed="13.89" length="20.00" shape="3.20,-1.60 12.80,-1.60"/>
    </edge>
    <edge id="A1A0" from="A1" to="A0" priority="-1">
        <lane id="A1A0_0" index="0" speed="13.89" length="20.00" shape="-1.60,16.80 -1.60,3.20"/>
    </edge>
    <edge id="A1B1" from="A1" to="B1" priority="-1">
        <lane id="A1B1_0" index="0" speed="13.89" length="20.00" shape="3.20,18.40 12.80,18.40"/>
    </edge>
    <edge id="B0A0" from="B0" to="A0" priority="-1">
        <lane id="B0A0_0" index="0" speed="13.89" length="20.00" shape="12.80,1.60 3.20,1.60"/>
    </edge>
    <edge id="B0B1" from="B0" to="B1" priority="-1">
        <lane id="B0B1_0" index="0" speed="13.89" length="20.00" shape="21.60,7.20 21.60,12.80"/>
    </edge>
    <edge id="B0C0" from="B0" to="C0" priority="-1">
        <lane id="B0C0_0" index="0" speed="13.89" length="20.00" shape="27.20,-1.60 36.80,-1.60"/>
    </edge>
    <edge id="B1A1" from="B1" to="A1" priority="-1">
        <lane id="B1A1_0" index="0" speed="13.89" length="20.00" shape="12.80,21.60 3.20,21.60"/>
    </edge>
    <edge id="B1B0" from="B1" to="B0" priority="-1">
        <lane id="B1B0_0" index="0" speed="13.89" length="20.00" shape="18.40,12.80 18.40,7.20"/>
    </edge>
    <edge id="B1C1" from="B1" to="C1" priority="-1">
        <lane id="B1C1_0" index="0" speed="13.89" length="20.00" shape="27.20,18.40 36.80,18.40"/>
    </edge>
    <edge id="C0B0" from="C0" to="B0" priority="-1">
        <lane id="C0B0_0" index="0" speed="13.89" length="20.00" shape="36.80,1.60 27.20,1.60"/>
    </edge>
    <edge id="C0C1" from="C0" to="C1" priority="-1">
        <lane id="C0C1_0" index="0" speed="13.89" length="20.00" shape="41.60,3.20 41.60,16.80"/>
    </edge>
    <edge id="C1B1" from="C1" to="B1" priority="-1">
        <lane id="C1B1_0" index="0" speed="13.89" length="20.00" shape="36.80,21.60 27.20,21.60"/>
    </edge>
    <edge id="C1C0" from="C1" to="C0" priority="-1">
        <lane id="C1C0_0" index="0" speed="13.89" length="20.00" shape="38.40,16.80 38.40,3.20"/>
    </edge>

    <junction id="A0" type="priority" x="0.00" y="0.00" incLanes="A1A0_0 B0A0_0" intLanes="" shape="-3.20,3.20 3.20,3.20 3.20,-3.20 -0.36,-2.49 -1.60,-1.60 -2.49,-0.36 -3.02,1.24">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="A1" type="priority" x="0.00" y="20.00" incLanes="B1A1_0 A0A1_0" intLanes="" shape="3.20,23.20 3.20,16.80 -3.20,16.80 -2.49,20.36 -1.60,21.60 -0.36,22.49 1.24,23.02">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="B0" type="priority" x="20.00" y="0.00" incLanes="B1B0_0 C0B0_0 A0B0_0" intLanes="" shape="16.80,7.20 23.20,7.20 23.64,4.98 24.20,4.20 24.98,3.64 25.98,3.31 27.20,3.20 27.20,-3.20 12.80,-3.20 12.80,3.20 15.02,3.64 15.80,4.20 16.36,4.98 16.69,5.98">
        <request index="0" response="001000" foes="001000"/>
        <request index="1" response="111000" foes="111000"/>
        <request index="2" response="000000" foes="100000"/>
        <request index="3" response="000000" foes="100011"/>
        <request index="4" response="000000" foes="000010"/>
        <request index="5" response="001100" foes="001110"/>
    </junction>
    <junction id="B1" type="priority" x="20.00" y="20.00" incLanes="C1B1_0 B0B1_0 A1B1_0" intLanes="" shape="27.20,23.20 27.20,16.80 24.98,16.36 24.20,15.80 23.64,15.02 23.31,14.02 23.20,12.80 16.80,12.80 16.36,15.02 15.80,15.80 15.02,16.36 14.02,16.69 12.80,16.80 12.80,23.20">
        <request index="0" response="000000" foes="001000"/>
        <request index="1" response="110000" foes="111000"/>
        <request index="2" response="100000" foes="100000"/>
        <request index="3" response="100011" foes="100011"/>
        <request index="4" response="000000" foes="000010"/>
        <request index="5" response="000000" foes="001110"/>
    </junction>
    <junction id="C0" type="priority" x="40.00" y="0.00" incLanes="C1C0_0 B0C0_0" intLanes="" shape="36.80,3.20 43.20,3.20 42.49,-0.36 41.60,-1.60 40.36,-2.49 38.76,-3.02 36.80,-3.20">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>
    <junction id="C1" type="priority" x="40.00" y="20.00" incLanes="C0C1_0 B1C1_0" intLanes="" shape="43.20,16.80 36.80,16.80 36.80,23.20 40.36,22.49 41.60,21.60 42.49,20.36 43.02,18.76">
        <request index="0" response="00" foes="00"/>
        <request index="1" response="00" foes="00"/>
    </junction>

    <connection from="A0A1" to="A1B1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from="A0B0" to="B0C0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="A0B0" to="B0B1" fromLane="0" toLane="0" dir="l" state="m"/>
    <connection from="A1A0" to="A0B0" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from="A1B1" to="B1B0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from="A1B1" to="B1C1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="B0A0" to="A0A1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from="B0B1" to="B1C1" fromLane="0" toLane="0" dir="r" state="m"/>
    <connection from="B0B1" to="B1A1" fromLane="0" toLane="0" dir="l" state="m"/>
    <connection from="B0C0" to="C0C1" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from="B1A1" to="A1A0" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from="B1B0" to="B0A0" fromLane="0" toLane="0" dir="r" state="m"/>
    <connection from="B1B0" to="B0C0" fromLane="0" toLane="0" dir="l" state="m"/>
    <connection from="B1C1" to="C1C0" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from="C0B0" to="B0B1" fromLane="0" toLane="0" dir="r" state="M"/>
    <connection from="C0B0" to="B0A0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="C0C1" to="C1B1" fromLane="0" toLane="0" dir="l" state="M"/>
    <connection from="C1B1" to="B1A1" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="C1B1" to="B1B0" fromLane="0" toLane="0" dir="l" state="m"/>
    <connection from="C1C0" to="C0B0" fromLane="0" toLane="0" dir="r" state="M"/>

</net>
