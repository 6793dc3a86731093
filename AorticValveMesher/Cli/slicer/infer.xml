<?xml version="1.0" encoding="utf-8"?>
<executable>
  <category>Aortic Valve</category>
  <title>AVM Predict Mesh from CT</title>
  <description><![CDATA[Predicts the valve's quad mesh (aortic root wall and three leaflets in the structured template layout) directly from a CT volume with the shipped networks: a localiser finds the valve centre, a crop around it goes through the model's network (UNet-Disp's displacement field, or UNet-GCN's graph-convolution blocks on CNN features, as the model's sidecar says), which moves the template's nodes. The mesh is in LPS millimetres with the template's arrays, like a fitted mesh.]]></description>
  <version>@AVM_VERSION@</version>
  <documentation-url></documentation-url>
  <license>BSD 3-Clause</license>
  <contributor>The AorticValveMesher developers</contributor>
  <acknowledgements><![CDATA[Method after Qian et al., Shape Deformation Networks for Automated Aortic Valve Finite Element Meshing from 3D CT Images. Uses VTK and OpenCV dnn.]]></acknowledgements>
  <parameters>
    <label>Input and output</label>
    <description><![CDATA[The CT and the predicted mesh.]]></description>
    <image type="scalar" fileExtensions=".nrrd,.nii.gz,.nii,.mha">
      <name>inputVolume</name>
      <index>0</index>
      <label>CT volume</label>
      <channel>input</channel>
      <description><![CDATA[Contrast CT of the aortic root (Hounsfield units).]]></description>
    </image>
    <geometry type="model" fileExtensions=".vtp">
      <name>outputMesh</name>
      <index>1</index>
      <label>Predicted mesh</label>
      <channel>output</channel>
      <description><![CDATA[Predicted quad mesh (template layout, LPS mm).]]></description>
    </geometry>
    <boolean>
      <name>refine</name>
      <longflag>refine</longflag>
      <label>Refine onto the CT</label>
      <description><![CDATA[After the prediction, pull the mesh onto the CT: wall nodes along their normals to the blood-to-wall edge, leaflet nodes to the darker sheet in the blood, with the template's smoothness and the leaflets' attachment kept on the wall (a few Ceres iterations).]]></description>
      <default>false</default>
    </boolean>
  </parameters>
  <parameters advanced="true">
    <label>Advanced</label>
    <description><![CDATA[Model, template and crop centre.]]></description>
    <file fileExtensions=".onnx">
      <name>model</name>
      <longflag>model</longflag>
      <label>Network model</label>
      <channel>input</channel>
      <description><![CDATA[Network model (.onnx with its .json sidecar naming the architecture, UNet-Disp or UNet-GCN); empty: the shipped Resources/Models/avm_unetdisp.onnx.]]></description>
    </file>
    <geometry type="model" fileExtensions=".vtp,.vtk">
      <name>templateMesh</name>
      <longflag>template</longflag>
      <label>Template</label>
      <channel>input</channel>
      <description><![CDATA[Quad template; empty: the shipped default template.]]></description>
    </geometry>
    <point multiple="false" coordinateSystem="lps">
      <name>centre</name>
      <longflag>centre</longflag>
      <label>Crop centre</label>
      <channel>input</channel>
      <description><![CDATA[Valve centre to crop around, instead of the localiser's (one markups point).]]></description>
    </point>
  </parameters>
</executable>
