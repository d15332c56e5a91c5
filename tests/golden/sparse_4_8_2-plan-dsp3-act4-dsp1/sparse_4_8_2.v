// golden case sparse_4_8_2-plan-dsp3-act4-dsp1
// Model sparse_4_8_2 (hash a904d26cdd9eb6a2), target xc7z020clg400-1, scheduled for 200 MHz.
// LATENCY = 16 cycles, II = 7 cycle(s): a vector taken at cycle t (in_valid && in_ready)
// appears at t + LATENCY with out_valid high; a new vector can be taken every II cycles.
// in_data: 4 x Q4.2 (4 bits each, element 0 in the least significant bits).
// out_data: 2 x Q8.4 (8 bits each, element 0 in the least significant bits).
`timescale 1ns / 1ps
`default_nettype none
module sparse_4_8_2 (
    input  wire                  clk,
    input  wire                  rst,
    input  wire                  in_valid,
    output wire                  in_ready,
    input  wire [15:0] in_data,
    output reg                   out_valid,
    output wire [15:0] out_data
);
    // ---- valid pipe: tap k is high k cycles after a vector was taken ----
    wire n_accept = in_valid & in_ready;
    reg [15:1] n_vp;
    always @(posedge clk) begin
        if (rst) n_vp <= 15'd0;
        else n_vp <= {n_vp[14:1], n_accept};
    end
    assign in_ready = ~rst & ~(|n_vp[6:1]);
    always @(posedge clk) begin
        if (rst) out_valid <= 1'b0;
        else out_valid <= n_vp[15];
    end

    // ---- datapath ----
    wire signed [3:0] n0_in0 = in_data[3:0];
    reg signed [3:0] n1_in0_q;
    always @(posedge clk) if (rst) n1_in0_q <= 4'd0; else if (n_accept) n1_in0_q <= n0_in0;
    wire signed [3:0] n2_in1 = in_data[7:4];
    reg signed [3:0] n3_in1_q;
    always @(posedge clk) if (rst) n3_in1_q <= 4'd0; else if (n_accept) n3_in1_q <= n2_in1;
    wire signed [0:0] n4_in2_unused = $signed(1'h0);
    wire signed [3:0] n5_in3 = in_data[15:12];
    reg signed [3:0] n6_in3_q;
    always @(posedge clk) if (rst) n6_in3_q <= 4'd0; else if (n_accept) n6_in3_q <= n5_in3;
    wire signed [3:0] n7_fc1_d0_xm = ({4{(n_vp[1] | n_vp[3])}} & n1_in0_q) | ({4{n_vp[2]}} & n6_in3_q);
    reg signed [3:0] n8_fc1_d0_xr;
    always @(posedge clk) if (rst) n8_fc1_d0_xr <= 4'd0; else n8_fc1_d0_xr <= n7_fc1_d0_xm;
    wire [1:0] n9_fc1_phase = {n_vp[3], n_vp[2]};
    wire signed [4:0] n10_fc1_d0_wr;
    sparse_4_8_2_rom0 u_n10_fc1_d0_wr (.clk(clk), .en(1'b1), .addr(n9_fc1_phase), .q(n10_fc1_d0_wr));
    wire signed [6:0] n11_fc1_d0_m = $signed({{3{n8_fc1_d0_xr[3]}}, n8_fc1_d0_xr}) * $signed({{2{n10_fc1_d0_wr[4]}}, n10_fc1_d0_wr});
    wire signed [3:0] n12_fc1_d0_b2 = $signed(4'h4);
    wire [0:0] n13_fc1_d0_one = 1'h1;
    wire [0:0] n14_fc1_d0_startm = ({1{(n_vp[1] | n_vp[3])}} & n13_fc1_d0_one);
    reg [0:0] n15_fc1_d0_start;
    always @(posedge clk) if (rst) n15_fc1_d0_start <= 1'd0; else n15_fc1_d0_start <= $signed(n14_fc1_d0_startm);
    wire signed [3:0] n16_fc1_d0_biasm = ({4{n_vp[1]}} & {{3{n4_in2_unused[0]}}, n4_in2_unused}) | ({4{n_vp[3]}} & n12_fc1_d0_b2);
    reg signed [3:0] n17_fc1_d0_bias;
    always @(posedge clk) if (rst) n17_fc1_d0_bias <= 4'd0; else n17_fc1_d0_bias <= n16_fc1_d0_biasm;
    wire signed [7:0] n18_fc1_d0_fb = n15_fc1_d0_start ? {{4{n17_fc1_d0_bias[3]}}, n17_fc1_d0_bias} : n20_fc1_d0_acc;
    wire signed [7:0] n19_fc1_d0_s = $signed({{1{n11_fc1_d0_m[6]}}, n11_fc1_d0_m}) + n18_fc1_d0_fb;
    reg signed [7:0] n20_fc1_d0_acc;
    always @(posedge clk) if (rst) n20_fc1_d0_acc <= 8'd0; else n20_fc1_d0_acc <= n19_fc1_d0_s;
    wire signed [7:0] n21_fc1_d0_r_q = n20_fc1_d0_acc;
    wire signed [8:0] n21_fc1_d0_r = $signed({{1{n21_fc1_d0_r_q[7]}}, n21_fc1_d0_r_q});
    reg signed [8:0] n22_fc1_u0_st;
    always @(posedge clk) if (n_vp[4]) n22_fc1_u0_st <= n21_fc1_d0_r;
    reg signed [8:0] n23_fc1_y0;
    always @(posedge clk) if (rst) n23_fc1_y0 <= 9'd0; else if (n_vp[5]) n23_fc1_y0 <= n22_fc1_u0_st;
    wire signed [3:0] n24_fc1_d1_xm = ({4{(n_vp[1] | n_vp[3])}} & n6_in3_q) | ({4{n_vp[2]}} & n3_in1_q);
    reg signed [3:0] n25_fc1_d1_xr;
    always @(posedge clk) if (rst) n25_fc1_d1_xr <= 4'd0; else n25_fc1_d1_xr <= n24_fc1_d1_xm;
    wire signed [5:0] n26_fc1_d1_wr;
    sparse_4_8_2_rom1 u_n26_fc1_d1_wr (.clk(clk), .en(1'b1), .addr(n9_fc1_phase), .q(n26_fc1_d1_wr));
    wire signed [7:0] n27_fc1_d1_m = $signed({{4{n25_fc1_d1_xr[3]}}, n25_fc1_d1_xr}) * $signed({{2{n26_fc1_d1_wr[5]}}, n26_fc1_d1_wr});
    wire signed [2:0] n28_fc1_d1_b7 = $signed(3'h4);
    wire [0:0] n29_fc1_d1_startm = ({1{(n_vp[1] | n_vp[2])}} & n13_fc1_d0_one);
    reg [0:0] n30_fc1_d1_start;
    always @(posedge clk) if (rst) n30_fc1_d1_start <= 1'd0; else n30_fc1_d1_start <= $signed(n29_fc1_d1_startm);
    wire signed [2:0] n31_fc1_d1_biasm = ({3{n_vp[1]}} & {{2{n4_in2_unused[0]}}, n4_in2_unused}) | ({3{n_vp[2]}} & n28_fc1_d1_b7);
    reg signed [2:0] n32_fc1_d1_bias;
    always @(posedge clk) if (rst) n32_fc1_d1_bias <= 3'd0; else n32_fc1_d1_bias <= n31_fc1_d1_biasm;
    wire signed [8:0] n33_fc1_d1_fb = n30_fc1_d1_start ? {{6{n32_fc1_d1_bias[2]}}, n32_fc1_d1_bias} : n35_fc1_d1_acc;
    wire signed [8:0] n34_fc1_d1_s = $signed({{1{n27_fc1_d1_m[7]}}, n27_fc1_d1_m}) + n33_fc1_d1_fb;
    reg signed [8:0] n35_fc1_d1_acc;
    always @(posedge clk) if (rst) n35_fc1_d1_acc <= 9'd0; else n35_fc1_d1_acc <= n34_fc1_d1_s;
    wire signed [8:0] n36_fc1_d1_r_q = n35_fc1_d1_acc;
    wire signed [8:0] n36_fc1_d1_r = n36_fc1_d1_r_q[8:0];
    reg signed [8:0] n37_fc1_u2_ps;
    always @(posedge clk) if (rst) n37_fc1_u2_ps <= 9'd0; else if (n_vp[3]) n37_fc1_u2_ps <= n35_fc1_d1_acc;
    reg signed [8:0] n38_fc1_y7;
    always @(posedge clk) if (rst) n38_fc1_y7 <= 9'd0; else if (n_vp[5]) n38_fc1_y7 <= n36_fc1_d1_r;
    wire signed [3:0] n39_fc1_d2_xm = ({4{n_vp[1]}} & n3_in1_q) | ({4{n_vp[2]}} & n1_in0_q);
    reg signed [3:0] n40_fc1_d2_xr;
    always @(posedge clk) if (rst) n40_fc1_d2_xr <= 4'd0; else n40_fc1_d2_xr <= n39_fc1_d2_xm;
    wire [0:0] n41_fc1_phase = {n_vp[2]};
    wire signed [3:0] n42_fc1_d2_wr;
    sparse_4_8_2_rom2 u_n42_fc1_d2_wr (.clk(clk), .en(1'b1), .addr(n41_fc1_phase), .q(n42_fc1_d2_wr));
    wire signed [6:0] n43_fc1_d2_m = $signed({{3{n40_fc1_d2_xr[3]}}, n40_fc1_d2_xr}) * $signed({{3{n42_fc1_d2_wr[3]}}, n42_fc1_d2_wr});
    wire signed [3:0] n44_fc1_d2_b1 = $signed(4'h8);
    wire signed [5:0] n45_fc1_d2_b3 = $signed(6'h10);
    wire signed [5:0] n46_fc1_d2_biasm = ({6{n_vp[1]}} & {{2{n44_fc1_d2_b1[3]}}, n44_fc1_d2_b1}) | ({6{n_vp[2]}} & n45_fc1_d2_b3);
    reg signed [5:0] n47_fc1_d2_bias;
    always @(posedge clk) if (rst) n47_fc1_d2_bias <= 6'd0; else n47_fc1_d2_bias <= n46_fc1_d2_biasm;
    wire signed [6:0] n48_fc1_d2_fb = n30_fc1_d1_start ? {{1{n47_fc1_d2_bias[5]}}, n47_fc1_d2_bias} : n50_fc1_d2_acc;
    wire signed [6:0] n49_fc1_d2_s = n43_fc1_d2_m + n48_fc1_d2_fb;
    reg signed [6:0] n50_fc1_d2_acc;
    always @(posedge clk) if (rst) n50_fc1_d2_acc <= 7'd0; else n50_fc1_d2_acc <= n49_fc1_d2_s;
    wire signed [6:0] n51_fc1_d2_r_q = n50_fc1_d2_acc;
    wire signed [8:0] n51_fc1_d2_r = $signed({{2{n51_fc1_d2_r_q[6]}}, n51_fc1_d2_r_q});
    reg signed [8:0] n52_fc1_u1_st;
    always @(posedge clk) if (n_vp[3]) n52_fc1_u1_st <= n51_fc1_d2_r;
    reg signed [8:0] n53_fc1_y1;
    always @(posedge clk) if (rst) n53_fc1_y1 <= 9'd0; else if (n_vp[5]) n53_fc1_y1 <= n52_fc1_u1_st;
    reg signed [8:0] n54_fc1_y3;
    always @(posedge clk) if (rst) n54_fc1_y3 <= 9'd0; else if (n_vp[5]) n54_fc1_y3 <= n51_fc1_d2_r;
    wire [7:0] n55_fc1_u2_sum_h;
    sparse_4_8_2_add #(.W(8), .SUB(0)) u_n55_fc1_u2_sum (.a(n20_fc1_d0_acc), .b(n37_fc1_u2_ps[7:0]), .s(n55_fc1_u2_sum_h));
    wire signed [7:0] n55_fc1_u2_sum = n55_fc1_u2_sum_h;
    wire signed [7:0] n56_fc1_u2_r_q = n55_fc1_u2_sum;
    wire signed [8:0] n56_fc1_u2_r = $signed({{1{n56_fc1_u2_r_q[7]}}, n56_fc1_u2_r_q});
    reg signed [8:0] n57_fc1_y2;
    always @(posedge clk) if (rst) n57_fc1_y2 <= 9'd0; else if (n_vp[5]) n57_fc1_y2 <= n56_fc1_u2_r;
    wire signed [8:0] n58_fc1_y5_const = $signed(9'h18);
    wire signed [9:0] n59_fc1_hard_tanh_e0_c_c = (($signed({{1{n23_fc1_y0[8]}}, n23_fc1_y0}) < $signed(10'h3e0)) ? $signed(10'h3e0) : (($signed({{1{n23_fc1_y0[8]}}, n23_fc1_y0}) > $signed(10'h20)) ? $signed(10'h20) : $signed({{1{n23_fc1_y0[8]}}, n23_fc1_y0})));
    wire signed [6:0] n59_fc1_hard_tanh_e0_c = n59_fc1_hard_tanh_e0_c_c[6:0];
    wire n59_fc1_hard_tanh_e0_c_c_unused = &{1'b0, n59_fc1_hard_tanh_e0_c_c[9:7]};
    wire signed [6:0] n60_fc1_hard_tanh_e0_q_x = n59_fc1_hard_tanh_e0_c;
    wire signed [6:0] n60_fc1_hard_tanh_e0_q_q = $signed({n60_fc1_hard_tanh_e0_q_x[6], n60_fc1_hard_tanh_e0_q_x[6:1]}) + $signed({6'd0, n60_fc1_hard_tanh_e0_q_x[0] & (1'b0 | n60_fc1_hard_tanh_e0_q_x[1])});
    wire signed [4:0] n60_fc1_hard_tanh_e0_q = (~((&n60_fc1_hard_tanh_e0_q_q[6:4]) | ~(|n60_fc1_hard_tanh_e0_q_q[6:4]))) ? (n60_fc1_hard_tanh_e0_q_q[6] ? 5'h10 : 5'hf) : n60_fc1_hard_tanh_e0_q_q[4:0];
    reg signed [4:0] n61_fc1_hard_tanh_y0;
    always @(posedge clk) if (rst) n61_fc1_hard_tanh_y0 <= 5'd0; else if (n_vp[6]) n61_fc1_hard_tanh_y0 <= n60_fc1_hard_tanh_e0_q;
    wire signed [9:0] n62_fc1_hard_tanh_e1_c_c = (($signed({{1{n53_fc1_y1[8]}}, n53_fc1_y1}) < $signed(10'h3e0)) ? $signed(10'h3e0) : (($signed({{1{n53_fc1_y1[8]}}, n53_fc1_y1}) > $signed(10'h20)) ? $signed(10'h20) : $signed({{1{n53_fc1_y1[8]}}, n53_fc1_y1})));
    wire signed [6:0] n62_fc1_hard_tanh_e1_c = n62_fc1_hard_tanh_e1_c_c[6:0];
    wire n62_fc1_hard_tanh_e1_c_c_unused = &{1'b0, n62_fc1_hard_tanh_e1_c_c[9:7]};
    wire signed [6:0] n63_fc1_hard_tanh_e1_q_x = n62_fc1_hard_tanh_e1_c;
    wire signed [6:0] n63_fc1_hard_tanh_e1_q_q = $signed({n63_fc1_hard_tanh_e1_q_x[6], n63_fc1_hard_tanh_e1_q_x[6:1]}) + $signed({6'd0, n63_fc1_hard_tanh_e1_q_x[0] & (1'b0 | n63_fc1_hard_tanh_e1_q_x[1])});
    wire signed [4:0] n63_fc1_hard_tanh_e1_q = (~((&n63_fc1_hard_tanh_e1_q_q[6:4]) | ~(|n63_fc1_hard_tanh_e1_q_q[6:4]))) ? (n63_fc1_hard_tanh_e1_q_q[6] ? 5'h10 : 5'hf) : n63_fc1_hard_tanh_e1_q_q[4:0];
    reg signed [4:0] n64_fc1_hard_tanh_y1;
    always @(posedge clk) if (rst) n64_fc1_hard_tanh_y1 <= 5'd0; else if (n_vp[6]) n64_fc1_hard_tanh_y1 <= n63_fc1_hard_tanh_e1_q;
    wire signed [9:0] n65_fc1_hard_tanh_e2_c_c = (($signed({{1{n57_fc1_y2[8]}}, n57_fc1_y2}) < $signed(10'h3e0)) ? $signed(10'h3e0) : (($signed({{1{n57_fc1_y2[8]}}, n57_fc1_y2}) > $signed(10'h20)) ? $signed(10'h20) : $signed({{1{n57_fc1_y2[8]}}, n57_fc1_y2})));
    wire signed [6:0] n65_fc1_hard_tanh_e2_c = n65_fc1_hard_tanh_e2_c_c[6:0];
    wire n65_fc1_hard_tanh_e2_c_c_unused = &{1'b0, n65_fc1_hard_tanh_e2_c_c[9:7]};
    wire signed [6:0] n66_fc1_hard_tanh_e2_q_x = n65_fc1_hard_tanh_e2_c;
    wire signed [6:0] n66_fc1_hard_tanh_e2_q_q = $signed({n66_fc1_hard_tanh_e2_q_x[6], n66_fc1_hard_tanh_e2_q_x[6:1]}) + $signed({6'd0, n66_fc1_hard_tanh_e2_q_x[0] & (1'b0 | n66_fc1_hard_tanh_e2_q_x[1])});
    wire signed [4:0] n66_fc1_hard_tanh_e2_q = (~((&n66_fc1_hard_tanh_e2_q_q[6:4]) | ~(|n66_fc1_hard_tanh_e2_q_q[6:4]))) ? (n66_fc1_hard_tanh_e2_q_q[6] ? 5'h10 : 5'hf) : n66_fc1_hard_tanh_e2_q_q[4:0];
    reg signed [4:0] n67_fc1_hard_tanh_y2;
    always @(posedge clk) if (rst) n67_fc1_hard_tanh_y2 <= 5'd0; else if (n_vp[6]) n67_fc1_hard_tanh_y2 <= n66_fc1_hard_tanh_e2_q;
    wire signed [9:0] n68_fc1_hard_tanh_e3_c_c = (($signed({{1{n54_fc1_y3[8]}}, n54_fc1_y3}) < $signed(10'h3e0)) ? $signed(10'h3e0) : (($signed({{1{n54_fc1_y3[8]}}, n54_fc1_y3}) > $signed(10'h20)) ? $signed(10'h20) : $signed({{1{n54_fc1_y3[8]}}, n54_fc1_y3})));
    wire signed [6:0] n68_fc1_hard_tanh_e3_c = n68_fc1_hard_tanh_e3_c_c[6:0];
    wire n68_fc1_hard_tanh_e3_c_c_unused = &{1'b0, n68_fc1_hard_tanh_e3_c_c[9:7]};
    wire signed [6:0] n69_fc1_hard_tanh_e3_q_x = n68_fc1_hard_tanh_e3_c;
    wire signed [6:0] n69_fc1_hard_tanh_e3_q_q = $signed({n69_fc1_hard_tanh_e3_q_x[6], n69_fc1_hard_tanh_e3_q_x[6:1]}) + $signed({6'd0, n69_fc1_hard_tanh_e3_q_x[0] & (1'b0 | n69_fc1_hard_tanh_e3_q_x[1])});
    wire signed [4:0] n69_fc1_hard_tanh_e3_q = (~((&n69_fc1_hard_tanh_e3_q_q[6:4]) | ~(|n69_fc1_hard_tanh_e3_q_q[6:4]))) ? (n69_fc1_hard_tanh_e3_q_q[6] ? 5'h10 : 5'hf) : n69_fc1_hard_tanh_e3_q_q[4:0];
    reg signed [4:0] n70_fc1_hard_tanh_y3;
    always @(posedge clk) if (rst) n70_fc1_hard_tanh_y3 <= 5'd0; else if (n_vp[6]) n70_fc1_hard_tanh_y3 <= n69_fc1_hard_tanh_e3_q;
    wire signed [9:0] n71_fc1_hard_tanh_e5_c_c = (($signed({{1{n58_fc1_y5_const[8]}}, n58_fc1_y5_const}) < $signed(10'h3e0)) ? $signed(10'h3e0) : (($signed({{1{n58_fc1_y5_const[8]}}, n58_fc1_y5_const}) > $signed(10'h20)) ? $signed(10'h20) : $signed({{1{n58_fc1_y5_const[8]}}, n58_fc1_y5_const})));
    wire signed [5:0] n71_fc1_hard_tanh_e5_c = n71_fc1_hard_tanh_e5_c_c[5:0];
    wire n71_fc1_hard_tanh_e5_c_c_unused = &{1'b0, n71_fc1_hard_tanh_e5_c_c[9:6]};
    wire signed [5:0] n72_fc1_hard_tanh_e5_q_x = n71_fc1_hard_tanh_e5_c;
    wire signed [5:0] n72_fc1_hard_tanh_e5_q_q = $signed({n72_fc1_hard_tanh_e5_q_x[5], n72_fc1_hard_tanh_e5_q_x[5:1]}) + $signed({5'd0, n72_fc1_hard_tanh_e5_q_x[0] & (1'b0 | n72_fc1_hard_tanh_e5_q_x[1])});
    wire signed [4:0] n72_fc1_hard_tanh_e5_q = (~((&n72_fc1_hard_tanh_e5_q_q[5:4]) | ~(|n72_fc1_hard_tanh_e5_q_q[5:4]))) ? (n72_fc1_hard_tanh_e5_q_q[5] ? 5'h10 : 5'hf) : n72_fc1_hard_tanh_e5_q_q[4:0];
    reg signed [4:0] n73_fc1_hard_tanh_y5;
    always @(posedge clk) if (rst) n73_fc1_hard_tanh_y5 <= 5'd0; else if (n_vp[6]) n73_fc1_hard_tanh_y5 <= n72_fc1_hard_tanh_e5_q;
    wire signed [9:0] n74_fc1_hard_tanh_e7_c_c = (($signed({{1{n38_fc1_y7[8]}}, n38_fc1_y7}) < $signed(10'h3e0)) ? $signed(10'h3e0) : (($signed({{1{n38_fc1_y7[8]}}, n38_fc1_y7}) > $signed(10'h20)) ? $signed(10'h20) : $signed({{1{n38_fc1_y7[8]}}, n38_fc1_y7})));
    wire signed [6:0] n74_fc1_hard_tanh_e7_c = n74_fc1_hard_tanh_e7_c_c[6:0];
    wire n74_fc1_hard_tanh_e7_c_c_unused = &{1'b0, n74_fc1_hard_tanh_e7_c_c[9:7]};
    wire signed [6:0] n75_fc1_hard_tanh_e7_q_x = n74_fc1_hard_tanh_e7_c;
    wire signed [6:0] n75_fc1_hard_tanh_e7_q_q = $signed({n75_fc1_hard_tanh_e7_q_x[6], n75_fc1_hard_tanh_e7_q_x[6:1]}) + $signed({6'd0, n75_fc1_hard_tanh_e7_q_x[0] & (1'b0 | n75_fc1_hard_tanh_e7_q_x[1])});
    wire signed [4:0] n75_fc1_hard_tanh_e7_q = (~((&n75_fc1_hard_tanh_e7_q_q[6:4]) | ~(|n75_fc1_hard_tanh_e7_q_q[6:4]))) ? (n75_fc1_hard_tanh_e7_q_q[6] ? 5'h10 : 5'hf) : n75_fc1_hard_tanh_e7_q_q[4:0];
    reg signed [4:0] n76_fc1_hard_tanh_y7;
    always @(posedge clk) if (rst) n76_fc1_hard_tanh_y7 <= 5'd0; else if (n_vp[6]) n76_fc1_hard_tanh_y7 <= n75_fc1_hard_tanh_e7_q;
    wire signed [4:0] n77_fc2_d0_xm = ({5{n_vp[7]}} & n64_fc1_hard_tanh_y1) | ({5{n_vp[8]}} & n67_fc1_hard_tanh_y2) | ({5{(n_vp[9] | n_vp[13])}} & n73_fc1_hard_tanh_y5) | ({5{n_vp[10]}} & n76_fc1_hard_tanh_y7) | ({5{n_vp[11]}} & n61_fc1_hard_tanh_y0) | ({5{n_vp[12]}} & n70_fc1_hard_tanh_y3);
    reg signed [4:0] n78_fc2_d0_xr;
    always @(posedge clk) if (rst) n78_fc2_d0_xr <= 5'd0; else n78_fc2_d0_xr <= n77_fc2_d0_xm;
    wire [2:0] n79_fc2_phase = {(n_vp[11] | n_vp[12] | n_vp[13]), (n_vp[9] | n_vp[10] | n_vp[13]), (n_vp[8] | n_vp[10] | n_vp[12])};
    wire signed [4:0] n80_fc2_d0_wr;
    sparse_4_8_2_rom3 u_n80_fc2_d0_wr (.clk(clk), .en(1'b1), .addr(n79_fc2_phase), .q(n80_fc2_d0_wr));
    wire signed [8:0] n81_fc2_d0_m = $signed({{4{n78_fc2_d0_xr[4]}}, n78_fc2_d0_xr}) * $signed({{4{n80_fc2_d0_wr[4]}}, n80_fc2_d0_wr});
    wire signed [5:0] n82_fc2_d0_b1 = $signed(6'h20);
    wire [0:0] n83_fc2_d0_startm = ({1{(n_vp[7] | n_vp[11])}} & n13_fc1_d0_one);
    reg [0:0] n84_fc2_d0_start;
    always @(posedge clk) if (rst) n84_fc2_d0_start <= 1'd0; else n84_fc2_d0_start <= $signed(n83_fc2_d0_startm);
    wire signed [5:0] n85_fc2_d0_biasm = ({6{n_vp[7]}} & n82_fc2_d0_b1) | ({6{n_vp[11]}} & n45_fc1_d2_b3);
    reg signed [5:0] n86_fc2_d0_bias;
    always @(posedge clk) if (rst) n86_fc2_d0_bias <= 6'd0; else n86_fc2_d0_bias <= n85_fc2_d0_biasm;
    wire signed [9:0] n87_fc2_d0_fb = n84_fc2_d0_start ? {{4{n86_fc2_d0_bias[5]}}, n86_fc2_d0_bias} : n89_fc2_d0_acc;
    wire signed [9:0] n88_fc2_d0_s = $signed({{1{n81_fc2_d0_m[8]}}, n81_fc2_d0_m}) + n87_fc2_d0_fb;
    reg signed [9:0] n89_fc2_d0_acc;
    always @(posedge clk) if (rst) n89_fc2_d0_acc <= 10'd0; else n89_fc2_d0_acc <= n88_fc2_d0_s;
    wire signed [9:0] n90_fc2_d0_r_x = n89_fc2_d0_acc;
    wire signed [6:0] n90_fc2_d0_r_q = $signed(n90_fc2_d0_r_x[9:3]);
    wire n90_fc2_d0_r_x_unused = &{1'b0, n90_fc2_d0_r_x[2:0]};
    wire signed [7:0] n90_fc2_d0_r = $signed({{1{n90_fc2_d0_r_q[6]}}, n90_fc2_d0_r_q});
    reg signed [7:0] n91_fc2_u1_st;
    always @(posedge clk) if (n_vp[12]) n91_fc2_u1_st <= n90_fc2_d0_r;
    reg signed [7:0] n92_fc2_y1;
    always @(posedge clk) if (n_vp[15]) n92_fc2_y1 <= n91_fc2_u1_st;
    reg signed [7:0] n93_fc2_y0;
    always @(posedge clk) if (n_vp[15]) n93_fc2_y0 <= n90_fc2_d0_r;
    wire n37_fc1_u2_ps_unused = &{1'b0, n37_fc1_u2_ps[8]};
    wire n_in_data_unused = &{1'b0, in_data[11:8]};

    assign out_data = {n92_fc2_y1, n93_fc2_y0};
endmodule
`default_nettype wire
