<?xml version='1.0' encoding='utf-8'?>
<TS version="2.1" language="zh_CN">
<context>
    <name>ChangePane</name>
    <message>
        <location filename="../../gui/change_pane.py" line="57" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="57" />
        <source>swipe</source>
        <translation>卷帘</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="58" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="58" />
        <source>difference</source>
        <translation>差值</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="68" />
        <source>Auto</source>
        <translation>自动</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="78" />
        <source>Apply weights</source>
        <translation>应用权重</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>id</source>
        <translation>编号</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>area m²</source>
        <translation>面积 m²</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>E</source>
        <translation>东坐标</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="87" />
        <source>N</source>
        <translation>北坐标</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="88" />
        <source>mean D</source>
        <translation>平均 D</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="88" />
        <source>review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="95" />
        <source>View</source>
        <translation>视图</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="100" />
        <source>Threshold D</source>
        <translation>阈值 D</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="101" />
        <source>Band weights</source>
        <translation>波段权重</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="111" />
        <source>Changed area</source>
        <translation>变化面积</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="112" />
        <source>Regions</source>
        <translation>变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="113" />
        <source>Legend</source>
        <translation>图例</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="116" />
        <source>Review</source>
        <translation>核查</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="117" />
        <source>No region selected.</source>
        <translation>未选择区域。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="118" />
        <source>Previous</source>
        <translation>上一个</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="119" />
        <source>Next</source>
        <translation>下一个</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="121" />
        <source>(unreviewed)</source>
        <translation>（未核查）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="127" />
        <source>comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="128" />
        <source>Save review</source>
        <translation>保存核查</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="129" />
        <source>Draw region</source>
        <translation>手绘区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="130" />
        <source>Draw a region the detector missed: click its corners on the map, double-click or Enter to finish, Esc to cancel</source>
        <translation>手绘漏检区域：在地图上依次点击其角点，双击或按回车结束，按 Esc 取消</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="132" />
        <source>Split</source>
        <translation>拆分</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="133" />
        <source>Cut the current region in parts along a line drawn across it</source>
        <translation>沿穿过当前区域绘制的线将其拆分</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="134" />
        <source>Merge selected</source>
        <translation>合并所选</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="135" />
        <source>Merge the regions selected in the table (Ctrl+click) into one</source>
        <translation>将表中所选区域（Ctrl+单击）合并为一个</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="136" />
        <source>Delete</source>
        <translation>删除</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="137" />
        <source>Undo an edit: delete the current drawn, merged or split region</source>
        <translation>撤销编辑：删除当前手绘、合并或拆分的区域</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="146" />
        <source>Class</source>
        <translation>类别</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="147" />
        <source>Severity (1–3, 3 most severe)</source>
        <translation>严重程度（1–3，3 为最严重）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="245" />
        <source>Change classes of D, regions seeded above {0:.1f}:</source>
        <translation>D 的变化等级（区域种子阈值 {0:.1f} 以上）：</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="148" />
        <source>Comment</source>
        <translation>备注</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="170" />
        <source>erosion</source>
        <translation>冲刷侵蚀</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="170" />
        <source>scour</source>
        <translation>淘刷</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="170" />
        <source>deposition</source>
        <translation>淤积</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="171" />
        <source>rockfall / collapse</source>
        <translation>落石 / 坍塌</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="172" />
        <source>revetment or dike damage</source>
        <translation>护岸或丁坝损毁</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="173" />
        <source>vegetation</source>
        <translation>植被</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="173" />
        <source>water-level effect</source>
        <translation>水位影响</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="174" />
        <source>false alarm</source>
        <translation>误报</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="174" />
        <source>other</source>
        <translation>其他</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="233" />
        <source>{0:,.1f} m² ({1:.2f} % of the common coverage)</source>
        <translation>{0:,.1f} m²（占共同覆盖区的 {1:.2f} %）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="251" />
        <source>drawn</source>
        <translation>手绘</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="251" />
        <source>merged</source>
        <translation>合并</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="251" />
        <source>split</source>
        <translation>拆分</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="284" />
        <source>Drawing a region: {0} point(s). Click the corners on the map; double-click or Enter to finish, Backspace to undo, Esc to cancel.</source>
        <translation>正在绘制区域：{0} 个点。在地图上点击角点；双击或按回车结束，退格键撤销，Esc 取消。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="288" />
        <source>Cut line: {0} point(s). Click across the region; double-click or Enter to cut, Esc to cancel.</source>
        <translation>拆分线：{0} 个点。在区域上横穿点击；双击或按回车拆分，Esc 取消。</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="47" />
        <source>IR-MAD (robust to lighting)</source>
        <translation>IR-MAD（对光照稳健）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="46" />
        <source>Difference (paper)</source>
        <translation>差值法（论文方法）</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="48" />
        <source>Ignore moved shadows</source>
        <translation>忽略移动的阴影</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="49" />
        <source>Ignore vegetation</source>
        <translation>忽略植被</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="50" />
        <source>Ignore calm water</source>
        <translation>忽略平静水面</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="52" />
        <source>Surfaces smooth in both epochs are left out as water; untick to find a sand bar deposited on calm water</source>
        <translation>两期都平滑的表面按水面排除；取消勾选可发现平静水面上新淤积的沙洲</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="54" />
        <source>Detect again</source>
        <translation>重新检测</translation>
    </message>
    <message>
        <location filename="../../gui/change_pane.py" line="109" />
        <source>Change method</source>
        <translation>变化检测方法</translation>
    </message>
</context>
<context>
    <name>Exports</name>
    <message>
        <location filename="../../gui/exports.py" line="26" />
        <location filename="../../gui/exports.py" line="43" />
        <source>Open a run with a change map first.</source>
        <translation>请先打开含有变化图的运行目录。</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="28" />
        <source>Export change polygons and rasters to</source>
        <translation>导出变化多边形和栅格到</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="45" />
        <source>Export PDF report</source>
        <translation>导出 PDF 报告</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="52" />
        <source>en</source>
        <comment>the language code of the PDF report (one of: en, zh)</comment>
        <translation>zh</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="65" />
        <source>&lt;b&gt;Waterway Inspector {0}&lt;/b&gt;&lt;br&gt;EKF POS refinement, orthophoto mosaics and multi-band difference change detection for low-overlap UAV river surveys.</source>
        <translation>&lt;b&gt;航道巡检 {0}&lt;/b&gt;&lt;br&gt;基于扩展卡尔曼滤波的 POS 优化、正射影像拼接与多波段差分变化检测，适用于低重叠度无人机河道航测。</translation>
    </message>
    <message>
        <location filename="../../gui/exports.py" line="70" />
        <source>Ctrl+N new inspection · F5 refine POS · F6 build DOMs · F7 detect changes · F9 run all · Esc cancel&lt;br&gt;Ctrl+O open · Ctrl+S save · Ctrl+P PDF report · Ctrl+E export changes&lt;br&gt;Swipe view: drag the divider, ← / → nudge it (Shift: ten times further)</source>
        <translation>Ctrl+N 新建巡检 · F5 优化 POS · F6 生成正射影像 · F7 变化检测 · F9 全部运行 · Esc 取消&lt;br&gt;Ctrl+O 打开 · Ctrl+S 保存 · Ctrl+P PDF 报告 · Ctrl+E 导出变化&lt;br&gt;卷帘视图：拖动分隔线，← / → 微调（Shift：十倍距离）</translation>
    </message>
</context>
<context>
    <name>FlightPathPane</name>
    <message>
        <location filename="../../gui/panes.py" line="103" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="104" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="107" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="108" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="112" />
        <source>Epoch</source>
        <translation>时相</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="131" />
        <source>raw POS</source>
        <translation>原始 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="138" />
        <source>refined POS</source>
        <translation>优化后 POS</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="153" />
        <source>check: disagrees</source>
        <translation>检查：不一致</translation>
    </message>
</context>
<context>
    <name>LayersPane</name>
    <message>
        <location filename="../../gui/panes.py" line="38" />
        <location filename="../../gui/panes.py" line="86" />
        <source>Change map</source>
        <translation>变化图</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="38" />
        <location filename="../../gui/panes.py" line="86" />
        <source>Footprints</source>
        <translation>像片覆盖范围</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="38" />
        <location filename="../../gui/panes.py" line="86" />
        <source>DOMs (before/after)</source>
        <translation>正射影像（前/后）</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="47" />
        <source>Up</source>
        <translation>上移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="47" />
        <source>Down</source>
        <translation>下移</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="51" />
        <source>Opacity</source>
        <translation>不透明度</translation>
    </message>
</context>
<context>
    <name>MainWindow</name>
    <message>
        <location filename="../../gui/main_window.py" line="52" />
        <source>Waterway Inspector</source>
        <translation>航道巡检 Waterway Inspector</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="69" />
        <source>Layers</source>
        <translation>图层</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="70" />
        <source>Flight path</source>
        <translation>航线</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="71" />
        <source>Change</source>
        <translation>变化</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="72" />
        <source>EKF residuals</source>
        <translation>EKF 残差</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="73" />
        <source>Log</source>
        <translation>日志</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="122" />
        <location filename="../../gui/main_window.py" line="448" />
        <source>E — N —</source>
        <translation>东 — 北 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="124" />
        <source>GSD —</source>
        <translation>地面分辨率 —</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="144" />
        <source>&amp;File</source>
        <translation>文件(&amp;F)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="145" />
        <source>&amp;New inspection…</source>
        <translation>新建巡检(&amp;N)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="146" />
        <source>Pick the flights, check them, choose the options and run</source>
        <translation>选择航测、检查数据、设置选项并运行</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="147" />
        <source>&amp;Open project…</source>
        <translation>打开项目(&amp;O)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="148" />
        <source>&amp;Save project</source>
        <translation>保存项目(&amp;S)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="150" />
        <source>Add &amp;before survey…</source>
        <translation>添加前期航测(&amp;B)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="151" />
        <source>Add &amp;after survey…</source>
        <translation>添加后期航测(&amp;A)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="152" />
        <source>Open &amp;run folder…</source>
        <translation>打开运行目录(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="154" />
        <source>Export PDF &amp;report…</source>
        <translation>导出 PDF 报告(&amp;R)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="155" />
        <source>Export change &amp;polygons / GeoTIFF…</source>
        <translation>导出变化多边形 / GeoTIFF(&amp;P)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="156" />
        <source>Recent projects</source>
        <translation>最近的项目</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="159" />
        <source>&amp;Quit</source>
        <translation>退出(&amp;Q)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="160" />
        <source>&amp;Edit</source>
        <translation>编辑(&amp;E)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="161" />
        <source>&amp;Undo review edit</source>
        <translation>撤销审核修改(&amp;U)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="162" />
        <source>&amp;Redo review edit</source>
        <translation>重做审核修改(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="165" />
        <source>&amp;Process</source>
        <translation>处理(&amp;P)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="166" />
        <source>&amp;Refine POS</source>
        <translation>优化 POS(&amp;R)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="167" />
        <source>Build &amp;DOMs</source>
        <translation>生成正射影像(&amp;D)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="168" />
        <source>Detect &amp;changes</source>
        <translation>变化检测(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="169" />
        <source>Run &amp;all</source>
        <translation>全部运行(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="170" />
        <source>&amp;Cancel</source>
        <translation>取消(&amp;C)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="172" />
        <source>Output C&amp;RS...</source>
        <translation>输出坐标系(&amp;R)...</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="173" />
        <source>Reviewer &amp;name…</source>
        <translation>审核人姓名(&amp;N)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="174" />
        <source>Processing c&amp;luster…</source>
        <translation>处理集群(&amp;L)…</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="175" />
        <source>&amp;View</source>
        <translation>视图(&amp;V)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="178" />
        <source>&amp;Help</source>
        <translation>帮助(&amp;H)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="179" />
        <source>&amp;About</source>
        <translation>关于(&amp;A)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="180" />
        <source>&amp;Keyboard shortcuts</source>
        <translation>快捷键(&amp;K)</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="181" />
        <source>Main</source>
        <translation>主工具栏</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="234" />
        <source>cannot write to the output folder: {0}</source>
        <translation>无法写入输出文件夹：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="276" />
        <source>Start a new inspection or add the before survey first (File menu).</source>
        <translation>请先新建巡检或添加前期航测（文件菜单）。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="291" />
        <source>Processing cluster</source>
        <translation>处理集群</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="292" />
        <source>Dask scheduler address (tcp://host:8786); its workers must see the surveys and the run folder under the same paths. Empty: this computer's cores.</source>
        <translation>Dask 调度器地址（tcp://host:8786）；其工作节点须能以相同路径访问航测影像和运行文件夹。留空：使用本机的处理器核心。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="298" />
        <source>this computer</source>
        <translation>本机</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="299" />
        <source>Processing on: {0}</source>
        <translation>处理位置：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="306" />
        <source>UTM zone of the survey (WGS 84, automatic)</source>
        <translation>测区所在 UTM 带（WGS 84，自动）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="308" />
        <source>CGCS2000 geographic, EPSG:4490 (computed in its Gauss-Krüger zone)</source>
        <translation>CGCS2000 地理坐标，EPSG:4490（在对应高斯-克吕格带中计算）</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="309" />
        <source>EPSG:{0}, CGCS2000 3-degree Gauss-Krüger, central meridian {1}° E</source>
        <translation>EPSG:{0}，CGCS2000 3 度带高斯-克吕格，中央经线 {1}° E</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="322" />
        <source>Output CRS</source>
        <translation>输出坐标系</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="323" />
        <source>DOMs, change rasters and polygons are written in:</source>
        <translation>正射影像、变化栅格和多边形的输出坐标系：</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="341" />
        <source>Change detection needs an after survey: add it (File menu), then run again.</source>
        <translation>变化检测需要后期航测：请添加（文件菜单）后重新运行。</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="367" />
        <source>GSD {0:.3f} m</source>
        <translation>地面分辨率 {0:.3f} m</translation>
    </message>
    <message>
        <location filename="../../gui/main_window.py" line="452" />
        <source>E {0:,.1f}  N {1:,.1f}</source>
        <translation>东 {0:,.1f}  北 {1:,.1f}</translation>
    </message>
</context>
<context>
    <name>MapView</name>
    <message>
        <location filename="../../gui/mapview.py" line="57" />
        <source>Easting (m)</source>
        <translation>东坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="58" />
        <source>Northing (m)</source>
        <translation>北坐标 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="410" />
        <source>Zoom to full extent</source>
        <translation>缩放至全图</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="410" />
        <source>Zoom to the before DOM</source>
        <translation>缩放至前期正射影像</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="411" />
        <source>Zoom to the after DOM</source>
        <translation>缩放至后期正射影像</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="411" />
        <source>Zoom to the change map</source>
        <translation>缩放至变化图</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="412" />
        <source>Zoom to the changed regions</source>
        <translation>缩放至变化区域</translation>
    </message>
    <message>
        <location filename="../../gui/mapview.py" line="420" />
        <source>Copy coordinate</source>
        <translation>复制坐标</translation>
    </message>
</context>
<context>
    <name>NewInspectionDialog</name>
    <message>
        <location filename="../../gui/new_inspection.py" line="85" />
        <source>Images with a position</source>
        <translation>有定位的影像</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="86" />
        <source>Files left out</source>
        <translation>未使用的文件</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="87" />
        <source>Camera</source>
        <translation>相机</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="88" />
        <source>Image size (px)</source>
        <translation>影像尺寸 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="89" />
        <source>Focal length (px)</source>
        <translation>焦距 (px)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="90" />
        <source>Intrinsics from</source>
        <translation>内参来源</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="91" />
        <source>Flight strips</source>
        <translation>航带数</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="92" />
        <source>First exposure</source>
        <translation>首次曝光</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="93" />
        <source>Last exposure</source>
        <translation>末次曝光</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="94" />
        <source>Height above ground (m)</source>
        <translation>相对地面高度 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="95" />
        <source>Native GSD (m)</source>
        <translation>原始地面分辨率 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="96" />
        <source>RTK fixed frames</source>
        <translation>RTK 固定解影像</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="97" />
        <source>before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="98" />
        <source>after</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="103" />
        <source>New inspection</source>
        <translation>新建巡检</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="114" />
        <source>e.g. Jiayu reach, spur dikes 3–7</source>
        <translation>例如：嘉鱼河段，丁坝 3–7</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="115" />
        <source>Image folder of the {0} flight</source>
        <translation>{0}航测的影像文件夹</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="116" />
        <source>optional: a later flight of the same reach</source>
        <translation>可选：同一河段的后期航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="117" />
        <source>Output (run) folder</source>
        <translation>输出（运行）文件夹</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="118" />
        <source>DEM</source>
        <translation>数字高程模型</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="118" />
        <source>GeoTIFF (*.tif *.tiff)</source>
        <translation>GeoTIFF 文件 (*.tif *.tiff)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="119" />
        <source>Ground / water elevation (m)</source>
        <translation>地面 / 水面高程 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="127" />
        <source>automatic (native)</source>
        <translation>自动（原始分辨率）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="129" />
        <source>lossless (DEFLATE)</source>
        <translation>无损 (DEFLATE)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="130" />
        <source>JPEG: about a sixth of the size, for sending</source>
        <translation>JPEG：约六分之一大小，便于发送</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="132" />
        <source>EKF + RTS smoother (the paper's method)</source>
        <translation>EKF + RTS 平滑（论文方法）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="133" />
        <source>EKF, forward pass only</source>
        <translation>EKF，仅前向滤波</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="133" />
        <source>bundle adjustment</source>
        <translation>光束法平差</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="134" />
        <source>none: the recorded POS</source>
        <translation>不优化：使用记录的 POS</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="138" />
        <source>automatic: the DJI wide camera (_W), else the most frames</source>
        <translation>自动：大疆广角相机（_W），否则取影像最多的相机</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="139" />
        <source>Area of interest</source>
        <translation>关注区域</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="139" />
        <source>GeoJSON (*.geojson *.json)</source>
        <translation>GeoJSON 文件 (*.geojson *.json)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="140" />
        <source>Water mask</source>
        <translation>水体掩膜</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="140" />
        <source>GeoJSON or raster (*.geojson *.json *.tif)</source>
        <translation>GeoJSON 或栅格文件 (*.geojson *.json *.tif)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="142" />
        <source>Before</source>
        <translation>前期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="142" />
        <source>After</source>
        <translation>后期</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="151" />
        <source>Run</source>
        <translation>运行</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="152" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="176" />
        <source>Flights</source>
        <translation>航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="178" />
        <source>Inspection name</source>
        <translation>巡检名称</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="179" />
        <source>Before flight</source>
        <translation>前期航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="180" />
        <source>After flight</source>
        <translation>后期航测</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="181" />
        <source>Camera (file name pattern)</source>
        <translation>相机（文件名模式）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="182" />
        <source>Processing</source>
        <translation>处理</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="184" />
        <source>Output folder</source>
        <translation>输出文件夹</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="185" />
        <source>DEM (optional)</source>
        <translation>数字高程模型（可选）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="187" />
        <source>Output GSD (m)</source>
        <translation>输出地面分辨率 (m)</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="188" />
        <source>DOM storage</source>
        <translation>DOM 存储方式</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="189" />
        <source>POS refinement</source>
        <translation>POS 优化</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="190" />
        <source>Area of interest (optional)</source>
        <translation>关注区域（可选）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="191" />
        <source>Water mask (optional)</source>
        <translation>水体掩膜（可选）</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="196" />
        <source>Warnings and problems</source>
        <translation>警告与问题</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="273" />
        <location filename="../../gui/new_inspection.py" line="333" />
        <source>Reading the {0} flight…</source>
        <translation>正在读取{0}航测…</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="309" />
        <source>{0}: cannot be used: {1}</source>
        <translation>{0}：无法使用：{1}</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="312" />
        <source>{0}: {1} file(s) left out: {2}</source>
        <translation>{0}：{1} 个文件未使用：{2}</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="315" />
        <source>No warning.</source>
        <translation>没有警告。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="335" />
        <source>Ready: one flight gives its DOM, seams and report; add the after flight later to detect changes.</source>
        <translation>就绪：单次航测生成正射影像、接缝精度和报告；之后添加后期航测即可检测变化。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="338" />
        <source>Ready: both flights, their DOMs, the change map and the report.</source>
        <translation>就绪：两次航测、正射影像、变化图和报告。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="344" />
        <source>Choose the folder of the before flight.</source>
        <translation>请选择前期航测的文件夹。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="348" />
        <source>The {0} flight cannot be used (see Warnings and problems).</source>
        <translation>{0}航测无法使用（见“警告与问题”）。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="351" />
        <source>The {0} flight is not read yet.</source>
        <translation>{0}航测尚未读取。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="355" />
        <source>Choose the output folder.</source>
        <translation>请选择输出文件夹。</translation>
    </message>
    <message>
        <location filename="../../gui/new_inspection.py" line="369" />
        <source>The output folder {0} is on removable media (a memory card or USB drive): outputs are slow to write there and lost with the card. Write there anyway?</source>
        <translation>输出文件夹 {0} 位于可移动存储（存储卡或 U 盘）上：写入缓慢，且会随存储卡丢失。仍要写入吗？</translation>
    </message>
</context>
<context>
    <name>PathRow</name>
    <message>
        <location filename="../../gui/new_inspection.py" line="60" />
        <source>Browse…</source>
        <translation>浏览…</translation>
    </message>
</context>
<context>
    <name>ProgressWidget</name>
    <message>
        <location filename="../../gui/tasks.py" line="22" />
        <source>Ready</source>
        <translation>就绪</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="26" />
        <location filename="../../gui/tasks.py" line="43" />
        <location filename="../../gui/tasks.py" line="49" />
        <source>Cancel</source>
        <translation>取消</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="36" />
        <source>Cancelling…</source>
        <translation>正在取消…</translation>
    </message>
</context>
<context>
    <name>ProjectFiles</name>
    <message>
        <location filename="../../gui/project_files.py" line="31" />
        <source>Drop a project file, a run folder or the image folders of a flight.</source>
        <translation>请拖入项目文件、运行文件夹或航测影像文件夹。</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="39" />
        <source>Open project</source>
        <translation>打开项目</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="39" />
        <location filename="../../gui/project_files.py" line="81" />
        <source>Projects (*.wwi)</source>
        <translation>项目文件 (*.wwi)</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="44" />
        <source>Open run folder</source>
        <translation>打开运行目录</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="58" />
        <source>{0} could not be opened: {1}: {2}</source>
        <translation>{0} 无法打开：{1}：{2}</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="63" />
        <source>{0} is not a run folder (it has no run.json): open a run folder or a project file, or start File → New inspection</source>
        <translation>{0} 不是运行文件夹（其中没有 run.json）：请打开运行文件夹或项目文件，或选择 文件 → 新建巡检</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="80" />
        <source>Save project</source>
        <translation>保存项目</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="91" />
        <source>cannot save the project: {0}</source>
        <translation>无法保存项目：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="105" />
        <source>Image folder of the {0} survey</source>
        <translation>{0}航测的影像目录</translation>
    </message>
    <message>
        <location filename="../../gui/project_files.py" line="119" />
        <source>The project {0} has unsaved changes. Save them?</source>
        <translation>项目 {0} 有未保存的更改。是否保存？</translation>
    </message>
</context>
<context>
    <name>ResidualPane</name>
    <message>
        <location filename="../../gui/panes.py" line="177" />
        <source>innovation (px)</source>
        <translation>新息 (像素)</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="179" />
        <source>NIS / dof</source>
        <translation>NIS / 自由度</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="180" />
        <source>exposure</source>
        <translation>曝光点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="182" />
        <source>Select an exposure in the flight path.</source>
        <translation>请在航线中选择一个曝光点。</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="233" />
        <source>{0} #{1} {2}: innovation {3:.2f} px, NIS {4:.2f} (bound {5:.2f}), ties {6:.0f} used / {7:.0f} rejected, correction dE {8:+.2f} m dN {9:+.2f} m dyaw {10:+.2f}°</source>
        <translation>{0} #{1} {2}：新息 {3:.2f} 像素，NIS {4:.2f}（界限 {5:.2f}），连接点 使用 {6:.0f} / 剔除 {7:.0f}，改正 dE {8:+.2f} m dN {9:+.2f} m d偏航 {10:+.2f}°</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="245" />
        <source>agrees with its neighbours</source>
        <translation>与相邻影像一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="245" />
        <source>DISAGREES with its neighbours</source>
        <translation>与相邻影像不一致</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="246" />
        <source>no check point with a neighbour</source>
        <translation>与相邻影像无检查点</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="247" />
        <source>n/a</source>
        <translation>无</translation>
    </message>
    <message>
        <location filename="../../gui/panes.py" line="248" />
        <source>; check points {0}: {1}</source>
        <translation>；检查点 {0}：{1}</translation>
    </message>
</context>
<context>
    <name>ReviewController</name>
    <message>
        <location filename="../../gui/review_controller.py" line="76" />
        <source>Reviewer name</source>
        <translation>审核人姓名</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="77" />
        <source>Name recorded with every review edit:</source>
        <translation>每次审核记录的姓名：</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="96" />
        <source>{0}: the reviews were not loaded; the file is kept and copied aside before the next save</source>
        <translation>{0}：审核结果未载入；该文件会保留，并在下次保存前另存一份副本</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="139" />
        <source>No region selected.</source>
        <translation>未选择区域。</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="163" />
        <source>Region {0} of {1} (id {2}, {3:.1f} m²)</source>
        <translation>第 {0} / {1} 个区域（编号 {2}，{3:.1f} m²）</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="199" />
        <source>Could not save the review: {0}</source>
        <translation>无法保存审核结果：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="219" />
        <source>the unreadable review file was kept as {0}</source>
        <translation>无法读取的审核文件已另存为 {0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="252" />
        <source>The edit was not made: {0}</source>
        <translation>未完成编辑：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="286" />
        <source>Choose the region to split first (Next/Previous or the table).</source>
        <translation>请先选择要拆分的区域（上一个/下一个或在表中选择）。</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="312" />
        <source>The region could not be cut along this line: {0}</source>
        <translation>无法沿此线分割该区域：{0}</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="324" />
        <source>Select the regions to merge in the table first (at least two, Ctrl+click).</source>
        <translation>请先在表格中选择要合并的区域（至少两个，Ctrl+单击）。</translation>
    </message>
    <message>
        <location filename="../../gui/review_controller.py" line="338" />
        <source>Only regions drawn, merged or split by the inspector can be deleted; mark a detected region as a false alarm instead.</source>
        <translation>只能删除巡检人员手绘、合并或拆分的区域；检测到的区域请标记为误报。</translation>
    </message>
</context>
<context>
    <name>TaskRunner</name>
    <message>
        <location filename="../../gui/tasks.py" line="78" />
        <source>A task is already running.</source>
        <translation>已有任务在运行。</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="110" />
        <source>{0}: done</source>
        <translation>{0}：完成</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="120" />
        <location filename="../../gui/tasks.py" line="129" />
        <source>{0}: failed</source>
        <translation>{0}：失败</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="122" />
        <source>{0} could not be shown: {1}</source>
        <translation>{0} 无法显示：{1}</translation>
    </message>
    <message>
        <location filename="../../gui/tasks.py" line="136" />
        <source>{0}: cancelled</source>
        <translation>{0}：已取消</translation>
    </message>
</context>
</TS>