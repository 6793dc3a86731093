<?xml version="1.0" encoding="utf-8"?>
<executable>
  <category>Aortic Valve</category>
  <title>AVM Export FE Mesh</title>
  <description><![CDATA[Writes a template-layout quad mesh (fitted or predicted) as a finite element mesh: 4-node shells (S4R / quad4) or layers of 8-node hexahedra (C3D8R / hex8) offset along the node normals, with node sets for every boundary set and landmark, element sets WALL LEAFLET0..2, placeholder linear elastic materials and a tie of each leaflet's attachment to the wall. Abaqus/CalculiX .inp, FEBio .feb or VTK .vtu.]]></description>
  <version>@AVM_VERSION@</version>
  <documentation-url></documentation-url>
  <license>BSD 3-Clause</license>
  <contributor>The AorticValveMesher developers</contributor>
  <acknowledgements><![CDATA[Method after Qian et al., Shape Deformation Networks for Automated Aortic Valve Finite Element Meshing from 3D CT Images.]]></acknowledgements>
  <parameters>
    <label>Input and output</label>
    <description><![CDATA[The quad mesh and the FE file.]]></description>
    <geometry type="model" fileExtensions=".vtp,.vtk">
      <name>inputMesh</name>
      <index>0</index>
      <label>Quad mesh</label>
      <channel>input</channel>
      <description><![CDATA[Fitted, predicted or template quad mesh (template layout, with ComponentId and node sets).]]></description>
    </geometry>
    <file fileExtensions=".inp,.feb,.vtu">
      <name>outputFile</name>
      <index>1</index>
      <label>FE mesh file</label>
      <channel>output</channel>
      <description><![CDATA[Output finite element mesh; its format is chosen by the Format parameter.]]></description>
    </file>
    <string-enumeration>
      <name>format</name>
      <longflag>format</longflag>
      <label>Format</label>
      <description><![CDATA[inp: Abaqus/CalculiX; feb: FEBio 4.0; vtu: VTK unstructured grid.]]></description>
      <default>inp</default>
      <element>inp</element>
      <element>feb</element>
      <element>vtu</element>
    </string-enumeration>
  </parameters>
  <parameters>
    <label>Elements</label>
    <description><![CDATA[Shells or solids, and the tissue thickness.]]></description>
    <boolean>
      <name>solid</name>
      <longflag>solid</longflag>
      <label>Solid hexahedra</label>
      <description><![CDATA[Hexahedra through the thickness instead of shells.]]></description>
      <default>false</default>
    </boolean>
    <integer>
      <name>layers</name>
      <longflag>layers</longflag>
      <label>Layers</label>
      <description><![CDATA[Hexahedra through the thickness (solid only).]]></description>
      <default>2</default>
      <constraints>
        <minimum>1</minimum>
        <maximum>16</maximum>
        <step>1</step>
      </constraints>
    </integer>
    <string>
      <name>thickness</name>
      <longflag>thickness</longflag>
      <label>Thickness (mm)</label>
      <description><![CDATA[Per component: wall=, leaflet= (all three) or leaflet0= .. leaflet2=, comma separated.]]></description>
      <default>wall=1.8,leaflet=0.4</default>
    </string>
  </parameters>
  <parameters advanced="true">
    <label>Demo load step</label>
    <description><![CDATA[A static step for a first simulation (.inp and .feb).]]></description>
    <boolean>
      <name>demoStep</name>
      <longflag>demo_step</longflag>
      <label>Append demo step</label>
      <description><![CDATA[.inp and .feb: rims fixed, pressure on the leaflets' aortic side.]]></description>
      <default>false</default>
    </boolean>
    <double>
      <name>pressure</name>
      <longflag>pressure</longflag>
      <label>Pressure (MPa)</label>
      <description><![CDATA[Pressure on the leaflets' aortic side in the demo step (0.0107 MPa = 80 mmHg).]]></description>
      <default>0.0107</default>
      <constraints>
        <minimum>-10</minimum>
        <maximum>10</maximum>
        <step>0.001</step>
      </constraints>
    </double>
  </parameters>
</executable>
